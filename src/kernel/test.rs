//! Kernel properties: unit integral, gradients against finite differences, compact support.
use super::*;
use glam::Vec2;

const H: f32 = 0.01;

/// `∫ f(r) 2πr dr` over `[0, h]` by the midpoint rule in f64.
fn radial_integral(f: impl Fn(f32) -> f32) -> f64 {
    let n = 200_000;
    let dr = H as f64 / n as f64;
    (0..n)
        .map(|i| {
            let r = (i as f64 + 0.5) * dr;
            f(r as f32) as f64 * 2.0 * std::f64::consts::PI * r * dr
        })
        .sum()
}

#[test]
fn each_kernel_integrates_to_one() {
    let poly6 = Poly6::new(H);
    let spiky = Spiky::new(H);
    let visc = Viscosity::new(H);
    for (name, integral) in [
        ("poly6", radial_integral(|r| poly6.value_r2(r * r))),
        ("spiky", radial_integral(|r| spiky.value(r))),
        ("viscosity", radial_integral(|r| visc.value(r))),
    ] {
        assert!(
            (integral - 1.0).abs() < 1e-4,
            "{name} integrates to {integral}"
        );
    }
}

#[test]
fn the_grid_quadrature_in_two_dimensions_agrees() {
    // A Cartesian quadrature, independent of the radial reduction above.
    let poly6 = Poly6::new(H);
    let n = 800;
    let d = 2.0 * H / n as f32;
    let mut sum = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            let p = Vec2::new(-H + (i as f32 + 0.5) * d, -H + (j as f32 + 0.5) * d);
            sum += poly6.value_r2(p.length_squared()) as f64 * (d * d) as f64;
        }
    }
    assert!(
        (sum - 1.0).abs() < 1e-3,
        "poly6 on a grid integrates to {sum}"
    );
}

#[test]
fn gradients_match_finite_differences() {
    let poly6 = Poly6::new(H);
    let spiky = Spiky::new(H);
    let eps = 1e-6f64;
    for &(x, y) in &[
        (0.002f32, 0.001f32),
        (-0.004, 0.003),
        (0.0001, -0.007),
        (0.006, 0.0),
    ] {
        let p = Vec2::new(x, y);
        // Central differences in f64 of the f32 kernels are too coarse; difference the formula.
        let fd = |f: &dyn Fn(Vec2) -> f32| {
            let dx = Vec2::new(eps as f32, 0.0);
            let dy = Vec2::new(0.0, eps as f32);
            Vec2::new(
                ((f(p + dx) as f64 - f(p - dx) as f64) / (2.0 * eps)) as f32,
                ((f(p + dy) as f64 - f(p - dy) as f64) / (2.0 * eps)) as f32,
            )
        };
        let g6 = poly6.gradient(p);
        let fd6 = fd(&|q| poly6.value_r2(q.length_squared()));
        assert!(
            (g6 - fd6).length() <= 2e-3 * g6.length(),
            "poly6 at {p}: {g6} vs {fd6}"
        );
        let gs = spiky.gradient(p);
        let fds = fd(&|q| spiky.value(q.length()));
        assert!(
            (gs - fds).length() <= 2e-3 * gs.length(),
            "spiky at {p}: {gs} vs {fds}"
        );
    }
}

#[test]
fn the_viscosity_laplacian_matches_finite_differences() {
    let visc = Viscosity::new(H);
    // 2D radial Laplacian: W'' + W'/r, by central differences in f64 of the formula.
    let w = |r: f64| {
        let h = H as f64;
        let c = 40.0 / (std::f64::consts::PI * h.powi(5));
        c * (h * r * r / 4.0
            - r.powi(3) / 9.0
            - 5.0 * h.powi(3) / 36.0
            - h.powi(3) / 6.0 * (r / h).ln())
    };
    for &r in &[0.001f64, 0.003, 0.005, 0.009] {
        let e = 1e-6;
        let d1 = (w(r + e) - w(r - e)) / (2.0 * e);
        let d2 = (w(r + e) - 2.0 * w(r) + w(r - e)) / (e * e);
        let fd = d2 + d1 / r;
        let lap = visc.laplacian(r as f32) as f64;
        assert!(
            (lap - fd).abs() <= 1e-3 * lap.abs(),
            "at r = {r}: {lap} vs {fd}"
        );
        // And the f32 kernel is the same function as the f64 formula above.
        assert!((visc.value(r as f32) as f64 - w(r)).abs() <= 1e-4 * w(r).abs().max(1.0));
    }
}

#[test]
fn every_kernel_vanishes_at_and_beyond_the_support() {
    let poly6 = Poly6::new(H);
    let spiky = Spiky::new(H);
    let visc = Viscosity::new(H);
    for r in [H, 1.0001 * H, 2.0 * H, 100.0 * H] {
        let v = Vec2::new(r, 0.0);
        assert_eq!(poly6.value_r2(r * r), 0.0);
        assert_eq!(poly6.gradient(v), Vec2::ZERO);
        assert_eq!(spiky.value(r), 0.0);
        assert_eq!(spiky.gradient(v), Vec2::ZERO);
        assert_eq!(visc.value(r), 0.0);
        assert_eq!(visc.laplacian(r), 0.0);
    }
    // And they are continuous there: just inside, each is nearly zero.
    let r = 0.999 * H;
    assert!(poly6.value_r2(r * r) < 1e-6 * poly6.value_r2(0.0));
    assert!(spiky.value(r) < 1e-6 * spiky.value(0.0));
    assert!(visc.laplacian(r) < 2e-3 * visc.laplacian(0.0));
}

#[test]
fn gradients_point_from_the_neighbour_inwards() {
    // W falls with distance, so ∇W points back towards the neighbour at the origin.
    let p = Vec2::new(0.003, 0.004);
    assert!(Poly6::new(H).gradient(p).dot(p) < 0.0);
    assert!(Spiky::new(H).gradient(p).dot(p) < 0.0);
    assert_eq!(Spiky::new(H).gradient(Vec2::ZERO), Vec2::ZERO);
}

#[test]
fn the_eight_lane_forms_give_the_scalar_values() {
    // Exactly equal (bit for bit but for the sign of a zero beyond the support).
    use wide::f32x8;
    let poly6 = Poly6::new(H);
    let spiky = Spiky::new(H);
    let visc = Viscosity::new(H);
    // Distances across the support, exactly at it, and beyond it.
    let distances: Vec<f32> = (0..=96).map(|i| H * i as f32 / 64.0).collect();
    for r in distances.chunks(8).filter(|c| c.len() == 8) {
        let lanes = f32x8::new(r.try_into().unwrap());
        let r2: Vec<f32> = r.iter().map(|r| r * r).collect();
        let poly = poly6.shape_r2_lanes(f32x8::new(r2.as_slice().try_into().unwrap()));
        let grad = spiky.gradient_magnitude_lanes(lanes);
        let lap = visc.laplacian_lanes(lanes);
        for k in 0..8 {
            assert_eq!(poly.to_array()[k], poly6.shape_r2(r2[k]), "r = {}", r[k]);
            assert_eq!(
                grad.to_array()[k],
                spiky.gradient_magnitude(r[k]),
                "r = {}",
                r[k]
            );
            assert_eq!(lap.to_array()[k], visc.laplacian(r[k]), "r = {}", r[k]);
        }
    }
}
