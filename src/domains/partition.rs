//! Slabs of grid columns, one per domain, balanced by fluid particles.

use std::ops::Range;

/// Domain `d` owns the whole grid's columns `starts[d]..starts[d + 1]`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Partition {
    starts: Vec<usize>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "{domains} domains need at least {domains} columns of grid cells, one each, but the tank has {columns}; use at most {columns} domains (--domains, or --workers without it)"
)]
pub struct TooManyDomains {
    pub domains: usize,
    pub columns: usize,
}

impl Partition {
    /// `domains` slabs of at least one column each, the boundaries placed so that each slab
    /// holds about the same number of the particles counted per column in `per_column`: each
    /// boundary on the side of a column nearer its share.
    pub fn balanced(per_column: &[usize], domains: usize) -> Result<Self, TooManyDomains> {
        let columns = per_column.len();
        if domains == 0 || domains > columns {
            return Err(TooManyDomains { domains, columns });
        }
        let total: usize = per_column.iter().sum();
        let mut starts = vec![0];
        // Particles in the columns before `c`; slab d - 1 is open and should end where `seen`
        // reaches d/domains of the total (compared scaled by `domains`). It closes before column
        // `c` once it holds that share, or when `seen` is nearer the share without `c` than with
        // it, or when only one column is left for each slab still to come.
        let mut seen = 0;
        for (c, &n) in per_column.iter().enumerate() {
            let d = starts.len();
            if d < domains && c > starts[d - 1] {
                let target = total * d;
                let (without, with) = (seen * domains, (seen + n) * domains);
                let nearer_without =
                    without < target && with > target && target - without < with - target;
                if without >= target || nearer_without || columns - c == domains - d {
                    starts.push(c);
                }
            }
            seen += n;
        }
        starts.push(columns);
        Ok(Self { starts })
    }

    pub fn domains(&self) -> usize {
        self.starts.len() - 1
    }

    /// The most particles of `per_column` one slab holds.
    pub fn busiest(&self, per_column: &[usize]) -> usize {
        (0..self.domains())
            .map(|d| per_column[self.range(d)].iter().sum())
            .max()
            .unwrap_or(0)
    }

    /// Whether new slabs are worth a redraw for the particles counted per column in
    /// `per_column`: these slabs' busiest holds more than `imbalance` (a share) above the mean,
    /// and [`Partition::balanced`] slabs differ and hold fewer in their busiest. Columns too
    /// coarse to do better leave the slabs as they are, however far from the mean.
    pub fn worth_redrawing(&self, per_column: &[usize], imbalance: f64) -> bool {
        let mean = per_column.iter().sum::<usize>() as f64 / self.domains() as f64;
        let busiest = self.busiest(per_column);
        busiest as f64 > (1.0 + imbalance) * mean
            && Partition::balanced(per_column, self.domains())
                .is_ok_and(|best| best != *self && best.busiest(per_column) < busiest)
    }

    /// The columns domain `d` owns.
    pub fn range(&self, d: usize) -> Range<usize> {
        self.starts[d]..self.starts[d + 1]
    }

    /// The domain that owns `column`.
    pub fn owner(&self, column: usize) -> usize {
        self.starts[1..].partition_point(|&s| s <= column)
    }

    /// Every domain that needs a particle in `column`: its owner, and the neighbour(s) whose
    /// halo column it is (the column just outside a slab on either side).
    pub fn recipients(&self, column: usize) -> impl Iterator<Item = usize> + '_ {
        let owner = self.owner(column).min(self.domains() - 1);
        let r = self.range(owner);
        let left = (column == r.start && owner > 0).then(|| owner - 1);
        let right = (column + 1 == r.end && owner + 1 < self.domains()).then_some(owner + 1);
        left.into_iter().chain([owner]).chain(right)
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn slabs_cover_every_column_once_and_balance_the_particles() {
        let per_column = [0, 10, 10, 10, 10, 0, 0, 0, 0, 0];
        for domains in 1..=10 {
            let p = Partition::balanced(&per_column, domains).unwrap();
            assert_eq!(p.domains(), domains);
            let mut next = 0;
            for d in 0..domains {
                let r = p.range(d);
                assert_eq!(r.start, next, "{domains}: {p:?}");
                assert!(!r.is_empty(), "{domains}: {p:?}");
                next = r.end;
                for c in r {
                    assert_eq!(p.owner(c), d);
                }
            }
            assert_eq!(next, per_column.len());
        }
        let two = Partition::balanced(&per_column, 2).unwrap();
        assert_eq!(two.range(0), 0..3, "20 particles each");
        let four = Partition::balanced(&per_column, 4).unwrap();
        let held: Vec<usize> = (0..4)
            .map(|d| per_column[four.range(d)].iter().sum())
            .collect();
        assert_eq!(held, [10, 10, 10, 10]);
    }

    #[test]
    fn slabs_are_redrawn_only_when_new_ones_would_relieve_the_busiest() {
        let per_column = [0, 10, 10, 10, 10, 0];
        let even = Partition::balanced(&per_column, 2).unwrap(); // 0..3, 3..6: 20 and 20
        assert_eq!(even.busiest(&per_column), 20);
        assert!(!even.worth_redrawing(&per_column, 0.05), "balanced");
        let moved = [0, 10, 10, 16, 10, 0]; // 20 against 26, mean 23: 13% above it
        assert!(
            !even.worth_redrawing(&moved, 0.05),
            "no cut does better than 26 in one slab"
        );
        let drifted = [0, 0, 10, 10, 20, 10]; // 10 against 40
        assert!(even.worth_redrawing(&drifted, 0.05));
        assert!(
            !even.worth_redrawing(&drifted, 0.7),
            "within a 70% allowance"
        );
        let best = Partition::balanced(&drifted, 2).unwrap();
        assert!(best.busiest(&drifted) < even.busiest(&drifted));
        assert!(!best.worth_redrawing(&drifted, 0.05), "already the best");
    }

    #[test]
    fn more_domains_than_columns_are_refused() {
        let e = Partition::balanced(&[1, 2, 3], 4).unwrap_err();
        assert!(e.to_string().contains("at most 3 domains"), "{e}");
    }

    #[test]
    fn a_border_column_goes_to_its_owner_and_the_neighbour_beside_it() {
        let p = Partition::balanced(&[1; 9], 3).unwrap(); // 0..3, 3..6, 6..9
        let all = |c| p.recipients(c).collect::<Vec<_>>();
        assert_eq!(all(0), [0]);
        assert_eq!(all(2), [0, 1]);
        assert_eq!(all(3), [0, 1]);
        assert_eq!(all(4), [1]);
        assert_eq!(all(8), [2]);
        let narrow = Partition::balanced(&[1; 3], 3).unwrap(); // one column each
        assert_eq!(narrow.recipients(1).collect::<Vec<_>>(), [0, 1, 2]);
    }
}
