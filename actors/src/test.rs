//! The protocol's properties, checked on every runtime through the same helpers.
use crate::{Batch, Failure, ForkJoin, ShareFn, WorkFn};
use std::sync::Arc;

pub(crate) type Pool = Box<dyn ForkJoin<u64, Arc<Vec<u64>>, String>>;
pub(crate) type MakePool =
    fn(usize, WorkFn<u64, Arc<Vec<u64>>, String>, ShareFn<Arc<Vec<u64>>>) -> Pool;

const FAIL: u64 = u64::MAX;
const PANIC: u64 = u64::MAX - 1;

/// Work: item i becomes shared[first + i] * 2 + its old value; `FAIL` fails, `PANIC` panics.
fn work() -> WorkFn<u64, Arc<Vec<u64>>, String> {
    Arc::new(|shared: &Arc<Vec<u64>>, batch: &mut Batch<u64>| {
        for (i, item) in batch.items.iter_mut().enumerate() {
            let s = shared[batch.first + i];
            if s == FAIL {
                return Err(format!("unlucky item {}", batch.first + i));
            }
            if s == PANIC {
                panic!("evil item {}", batch.first + i);
            }
            *item += 2 * s;
        }
        Ok(())
    })
}

fn share() -> ShareFn<Arc<Vec<u64>>> {
    Arc::new(Arc::clone)
}

fn batches(n: usize, count: usize) -> Vec<Batch<u64>> {
    (0..count)
        .map(|index| {
            let (first, end) = (index * n / count, (index + 1) * n / count);
            Batch {
                index,
                first,
                items: (first as u64..end as u64).collect(),
            }
        })
        .collect()
}

pub(crate) fn gathers_every_batch_in_order(make: MakePool) {
    for (workers, count) in [(1, 1), (2, 2), (3, 7), (4, 2), (2, 9)] {
        let mut pool = make(workers, work(), share());
        let shared = Arc::new((0..100u64).map(|x| x + 1).collect::<Vec<_>>());
        for _round in 0..3 {
            let gathered = pool
                .scatter_gather(batches(100, count), shared.clone())
                .unwrap();
            let items: Vec<u64> = gathered
                .batches
                .iter()
                .flat_map(|b| b.items.clone())
                .collect();
            let expected: Vec<u64> = (0..100u64).map(|i| i + 2 * (i + 1)).collect();
            assert_eq!(items, expected, "{workers} workers, {count} batches");
            assert_eq!(gathered.reports.len(), count);
            for (i, r) in gathered.reports.iter().enumerate() {
                assert_eq!((r.batch, r.worker), (i, i % workers));
            }
            // Every worker dropped its share before answering.
            assert_eq!(Arc::strong_count(&shared), 1);
        }
    }
}

pub(crate) fn a_failing_worker_is_named(make: MakePool) {
    let mut pool = make(3, work(), share());
    let mut data: Vec<u64> = (0..30).collect();
    data[17] = FAIL; // batch 1 of 3 (items 10..20), worker 1
    let err = pool
        .scatter_gather(batches(30, 3), Arc::new(data))
        .unwrap_err();
    assert_eq!(
        err,
        Failure::Failed {
            worker: 1,
            batch: 1,
            error: "unlucky item 17".into()
        }
    );
}

pub(crate) fn a_panicking_worker_is_named_and_the_pool_survives(make: MakePool) {
    let mut pool = make(2, work(), share());
    let mut data: Vec<u64> = (0..40).collect();
    data[35] = PANIC; // batch 3 of 4 (items 30..40), worker 1
    let err = pool
        .scatter_gather(batches(40, 4), Arc::new(data))
        .unwrap_err();
    assert_eq!(
        err,
        Failure::Panicked {
            worker: 1,
            batch: 3,
            message: "evil item 35".into()
        }
    );
    // The worker caught its panic: the same pool still answers.
    let ok = pool
        .scatter_gather(batches(40, 4), Arc::new((0..40).collect()))
        .unwrap();
    assert_eq!(ok.batches.len(), 4);
}

pub(crate) fn dropping_the_pool_ends_every_worker(make: MakePool) {
    let work = work();
    let pool = make(4, work.clone(), share());
    assert!(
        Arc::strong_count(&work) > 1,
        "the workers hold the work function"
    );
    drop(pool);
    assert_eq!(
        Arc::strong_count(&work),
        1,
        "every worker thread was joined"
    );
}

pub(crate) fn a_copying_share_gives_the_same_answer(make: MakePool) {
    let copy: ShareFn<Arc<Vec<u64>>> = Arc::new(|s: &Arc<Vec<u64>>| Arc::new(s.as_ref().clone()));
    let mut copying = make(3, work(), copy);
    let mut sharing = make(3, work(), share());
    let shared = Arc::new((0..50u64).collect::<Vec<_>>());
    let a = copying
        .scatter_gather(batches(50, 5), shared.clone())
        .unwrap();
    let b = sharing.scatter_gather(batches(50, 5), shared).unwrap();
    assert_eq!(a.batches, b.batches);
}

/// `SLOW` makes its item's batch take a while.
const SLOW: u64 = u64::MAX - 2;

pub(crate) fn a_reply_is_stamped_when_it_arrives(make: MakePool) {
    let slow: WorkFn<u64, Arc<Vec<u64>>, String> =
        Arc::new(|shared: &Arc<Vec<u64>>, batch: &mut Batch<u64>| {
            if shared[batch.first] == SLOW {
                std::thread::sleep(std::time::Duration::from_millis(300));
            }
            Ok(())
        });
    let mut pool = make(2, slow, share());
    let mut data: Vec<u64> = (0..20).collect();
    data[0] = SLOW; // batch 0 (worker 0) is slow; batch 1 (worker 1) answers at once
    let gathered = pool.scatter_gather(batches(20, 2), Arc::new(data)).unwrap();
    let fast = &gathered.reports[1];
    assert!(
        fast.reply < std::time::Duration::from_millis(150),
        "the fast worker's reply was charged {:?}, the slow one's wait",
        fast.reply
    );
    assert!(gathered.reports[0].busy >= std::time::Duration::from_millis(300));
}

/// Runs every helper above on one runtime.
macro_rules! protocol_tests {
    ($make:expr) => {
        #[test]
        fn gathers_every_batch_in_order() {
            crate::test::gathers_every_batch_in_order($make);
        }
        #[test]
        fn a_failing_worker_is_named() {
            crate::test::a_failing_worker_is_named($make);
        }
        #[test]
        fn a_panicking_worker_is_named_and_the_pool_survives() {
            crate::test::a_panicking_worker_is_named_and_the_pool_survives($make);
        }
        #[test]
        fn dropping_the_pool_ends_every_worker() {
            crate::test::dropping_the_pool_ends_every_worker($make);
        }
        #[test]
        fn a_reply_is_stamped_when_it_arrives() {
            crate::test::a_reply_is_stamped_when_it_arrives($make);
        }
        #[test]
        fn a_copying_share_gives_the_same_answer() {
            crate::test::a_copying_share_gives_the_same_answer($make);
        }
    };
}
pub(crate) use protocol_tests;
