//! The grid finds exactly the pairs a brute-force O(n²) search finds.
use super::Grid;
use glam::Vec2;

const H: f32 = 0.1;

fn brute_force(positions: &[Vec2], p: Vec2) -> Vec<usize> {
    (0..positions.len())
        .filter(|&j| (positions[j] - p).length_squared() < H * H)
        .collect()
}

/// Sorts `points` with a grid over `min..max` and checks every query against brute force.
fn check(points: &[Vec2], min: Vec2, max: Vec2) {
    let mut grid = Grid::new(min, max, H);
    let mut sorted = Vec::new();
    grid.sort(&[points], |p| *p, |_| 0, |_, _| {}, &mut sorted);
    let mut a = sorted.clone();
    let mut b = points.to_vec();
    a.sort_by(|p, q| p.to_array().partial_cmp(&q.to_array()).unwrap());
    b.sort_by(|p, q| p.to_array().partial_cmp(&q.to_array()).unwrap());
    assert_eq!(a, b, "the sort is a permutation");
    for &p in &sorted {
        // The three ranges are the query's rows in its order, the rows past the grid's edge empty.
        let mut visited = Vec::new();
        grid.for_each_candidate_range(p, |range| visited.push(range));
        let ranges = grid.candidate_ranges(p);
        assert!((1..=3).contains(&visited.len()));
        assert_eq!(ranges[..visited.len()], visited[..], "rows of {p}");
        assert!(ranges[visited.len()..].iter().all(|r| r.is_empty()));
        let mut from_grid = grid.neighbours(p, &sorted, H);
        from_grid.sort_unstable();
        assert_eq!(from_grid, brute_force(&sorted, p), "neighbours of {p}");
    }
}

/// A small deterministic generator (SplitMix64), so failures replay exactly.
fn random_points(n: usize, seed: u64, min: Vec2, max: Vec2) -> Vec<Vec2> {
    let mut s = seed;
    let mut next = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| min + (max - min) * Vec2::new(next(), next()))
        .collect()
}

#[test]
fn random_input_matches_brute_force() {
    for seed in 0..5 {
        let pts = random_points(800, seed, Vec2::ZERO, Vec2::new(1.0, 0.7));
        check(&pts, Vec2::ZERO, Vec2::new(1.0, 0.7));
    }
}

#[test]
fn every_particle_in_one_cell() {
    let pts = random_points(
        200,
        7,
        Vec2::new(0.3, 0.3),
        Vec2::new(0.3 + H * 0.99, 0.3 + H * 0.99),
    );
    check(&pts, Vec2::ZERO, Vec2::ONE);
}

#[test]
fn particles_exactly_on_cell_borders_and_domain_edges() {
    let mut pts = Vec::new();
    for i in 0..=10 {
        for j in 0..=10 {
            pts.push(Vec2::new(i as f32 * H, j as f32 * H));
            pts.push(Vec2::new(i as f32 * H, j as f32 * H + H * 0.5));
        }
    }
    check(&pts, Vec2::ZERO, Vec2::ONE);
}

#[test]
fn particles_outside_the_grid_box_are_still_found() {
    let pts = random_points(300, 11, Vec2::new(-0.5, -0.5), Vec2::new(1.5, 1.5));
    check(&pts, Vec2::ZERO, Vec2::ONE);
}

#[test]
fn a_single_particle_and_none() {
    check(&[Vec2::new(0.5, 0.5)], Vec2::ZERO, Vec2::ONE);
    check(&[], Vec2::ZERO, Vec2::ONE);
}

#[test]
fn the_sort_orders_cells_then_keys_and_reports_where_it_put_each_item() {
    // Items carry their input index; within a cell the key decides the order.
    let pts = random_points(500, 3, Vec2::ZERO, Vec2::ONE);
    let items: Vec<(Vec2, usize)> = pts.into_iter().enumerate().map(|(i, p)| (p, i)).collect();
    let mut grid = Grid::new(Vec2::ZERO, Vec2::ONE, H);
    let mut sorted = Vec::new();
    // `placed` reports each item at the index the sort wrote it to.
    let mut placed = vec![None; items.len()];
    // Keyed by the reverse of the input order, so the key, not the input, must decide.
    let n = items.len();
    grid.sort(
        &[&items],
        |it| it.0,
        |it| (n - it.1) as u32,
        |i, it| placed[i] = Some(it.1),
        &mut sorted,
    );
    let written: Vec<Option<usize>> = sorted.iter().map(|it| Some(it.1)).collect();
    assert_eq!(placed, written);
    for w in sorted.windows(2) {
        let cell = |p: Vec2| ((p.y / H) as usize, (p.x / H) as usize);
        if cell(w[0].0) == cell(w[1].0) {
            assert!(w[0].1 > w[1].1, "key order within a cell");
        } else {
            assert!(cell(w[0].0) < cell(w[1].0), "cells in row-major order");
        }
    }
}

#[test]
fn a_window_sorts_in_its_own_columns_from_several_runs_and_leaves_out_the_rest() {
    // Items carry their run and index; the window holds whole-grid columns 3..6 of 10.
    let whole = Grid::new(Vec2::ZERO, Vec2::new(1.0, 0.5), H);
    let mut window = whole.window(3, 3);
    let runs: Vec<Vec<(Vec2, usize)>> = (0..3)
        .map(|run| {
            random_points(200, 11 + run as u64, Vec2::ZERO, Vec2::new(1.0, 0.5))
                .into_iter()
                .enumerate()
                .map(|(i, p)| (p, run * 1000 + i))
                .collect()
        })
        .collect();
    let slices: Vec<&[(Vec2, usize)]> = runs.iter().map(Vec::as_slice).collect();
    let mut sorted = Vec::new();
    let mut seen = 0;
    window.sort(
        &slices,
        |it| {
            seen += 1;
            it.0
        },
        |it| it.1 as u32,
        |_, _| {},
        &mut sorted,
    );
    assert_eq!(seen, 600, "every item's position is read once");
    let inside = |it: &(Vec2, usize)| (3..6).contains(&whole.global_coords(it.0).0);
    let mut expected: Vec<usize> = runs
        .iter()
        .flatten()
        .filter(|it| inside(it))
        .map(|it| it.1)
        .collect();
    let mut got: Vec<usize> = sorted.iter().map(|it| it.1).collect();
    assert!(sorted.iter().all(inside), "nothing from outside the window");
    expected.sort_unstable();
    got.sort_unstable();
    assert!(!expected.is_empty() && expected.len() < 600);
    assert_eq!(got, expected, "everything inside it, once");
    // Each row's band over the window's columns is the items of that row, in cell then key order.
    let mut next = 0;
    for row in 0..window.rows() {
        let band = window.band(row, 3..6);
        assert_eq!(band.start, next);
        next = band.end;
        for w in sorted[band].windows(2) {
            let (c0, c1) = (whole.global_coords(w[0].0), whole.global_coords(w[1].0));
            assert!(c0.1 == row && c1.1 == row);
            assert!(c0.0 < c1.0 || (c0.0 == c1.0 && w[0].1 < w[1].1));
        }
    }
    assert_eq!(next, sorted.len());
}
