use super::{ActixPool, Placement};
use crate::test::{Pool, protocol_tests};

protocol_tests!(|k, work, share| -> Pool { Box::new(ActixPool::new(k, work, share).unwrap()) });

/// The same protocol on a `SyncArbiter`, except that placement is the scheduler's.
mod sync_arbiter {
    use super::*;
    use crate::{Batch, ForkJoin, ShareFn, WorkFn};
    use std::sync::Arc;

    #[test]
    fn gathers_every_batch_in_order_and_names_failures() {
        let work: WorkFn<u64, Arc<Vec<u64>>, String> =
            Arc::new(|s: &Arc<Vec<u64>>, b: &mut Batch<u64>| {
                for (i, x) in b.items.iter_mut().enumerate() {
                    if s[b.first + i] == 0 {
                        return Err(format!("zero at {}", b.first + i));
                    }
                    *x = s[b.first + i] * 3;
                }
                Ok(())
            });
        let share: ShareFn<Arc<Vec<u64>>> = Arc::new(Arc::clone);
        let mut pool =
            ActixPool::with_placement(3, work.clone(), share, Placement::SyncArbiter).unwrap();
        let shared = Arc::new((1..=50u64).collect::<Vec<_>>());
        let batches: Vec<Batch<u64>> = (0..7)
            .map(|index| {
                let (first, end) = (index * 50 / 7, (index + 1) * 50 / 7);
                Batch {
                    index,
                    first,
                    items: vec![0; end - first],
                }
            })
            .collect();
        let g = pool
            .scatter_gather(batches.clone(), shared.clone())
            .unwrap();
        let items: Vec<u64> = g.batches.iter().flat_map(|b| b.items.clone()).collect();
        assert_eq!(items, (1..=50u64).map(|x| 3 * x).collect::<Vec<_>>());
        assert!(g.reports.iter().all(|r| r.worker < 3));
        assert_eq!(Arc::strong_count(&shared), 1);
        let mut with_zero = (1..=50u64).collect::<Vec<_>>();
        with_zero[30] = 0;
        let err = pool
            .scatter_gather(batches, Arc::new(with_zero))
            .unwrap_err();
        assert!(err.to_string().contains("zero at 30"), "{err}");
        drop(pool);
        assert_eq!(
            Arc::strong_count(&work),
            1,
            "every sync worker thread ended"
        );
    }
}
