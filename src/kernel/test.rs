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

/// Each kernel of the [`Kernel`] interface, by name.
fn kernels() -> Vec<(&'static str, Kernels)> {
    KernelKind::ALL
        .iter()
        .map(|k| (k.name(), k.build(H)))
        .collect()
}

#[test]
fn every_kernel_of_the_interface_integrates_to_one_and_vanishes_at_its_support() {
    for (name, k) in kernels() {
        let integral = radial_integral(|r| k.value_r2(r * r));
        assert!(
            (integral - 1.0).abs() < 1e-4,
            "{name} integrates to {integral}"
        );
        for r in [H, 1.0001 * H, 3.0 * H] {
            assert_eq!(k.value_r2(r * r), 0.0, "{name} at {r}");
            assert_eq!(k.grad_over_r(r), 0.0, "{name} at {r}");
        }
        // Continuous there: just inside, W and ∇W are nearly zero.
        let r = 0.999 * H;
        assert!(k.value_r2(r * r) < 1e-5 * k.value_r2(0.0), "{name}");
    }
}

#[test]
fn every_kernels_gradient_is_the_derivative_of_its_w_and_falls_with_distance() {
    for (name, k) in kernels() {
        for i in 1..40 {
            let r = H * i as f32 / 40.0;
            let eps = 1e-3 * H;
            let (w_plus, w_minus) = (
                k.value_r2((r + eps) * (r + eps)) as f64,
                k.value_r2((r - eps) * (r - eps)) as f64,
            );
            let fd = (w_plus - w_minus) / (2.0 * eps as f64);
            let dw_dr = k.grad_over_r(r) as f64 * r as f64;
            // Müller's gradient is the spiky kernel's, not poly6's W: the others only.
            if k.kind() != KernelKind::Muller {
                assert!(
                    (dw_dr - fd).abs() <= 2e-3 * fd.abs().max(1e-3 * k.norm() as f64 / H as f64),
                    "{name} at r = {r}: dW/dr {dw_dr} against {fd}"
                );
            }
            assert!(dw_dr < 0.0, "{name} at r = {r}: W falls with distance");
        }
    }
}

#[test]
fn every_kernels_eight_lane_forms_give_its_scalar_values() {
    use wide::f32x8;
    let distances: Vec<f32> = (0..=96).map(|i| H * (i as f32 + 0.5) / 64.0).collect();
    for (name, kernels) in kernels() {
        with_kernel!(&kernels, |k| {
            for r in distances.chunks(8).filter(|c| c.len() == 8) {
                let lanes = f32x8::new(r.try_into().unwrap());
                let shape = k.shape_r2_lanes(lanes * lanes).to_array();
                let grad = k.grad_over_r_lanes(lanes).to_array();
                for j in 0..8 {
                    let (w, g) = (k.value_r2(r[j] * r[j]), k.grad_over_r(r[j]));
                    let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * b.abs().max(1e-30);
                    assert!(close(k.norm() * shape[j], w), "{name} W at {}", r[j]);
                    assert!(close(grad[j], g), "{name} ∇W at {}", r[j]);
                }
            }
        });
    }
}

/// Sums `term(offset)` over a square lattice of spacing `dx` around a particle, itself left out.
fn lattice_sum(dx: f32, reach: i32, term: impl Fn(Vec2) -> f64) -> f64 {
    let mut sum = 0.0;
    for i in -reach..=reach {
        for j in -reach..=reach {
            if (i, j) != (0, 0) {
                sum += term(Vec2::new(i as f32, j as f32) * dx);
            }
        }
    }
    sum
}

#[test]
fn the_consistent_kernels_sum_to_one_and_differentiate_exactly_on_the_rest_lattice() {
    // At its default support a kernel whose ∇W is W's own needs no lattice constant: the
    // lattice's Σ V W and first moment −Σ V r_x ∂W/∂x are 1 within 2% (Wendland's moment
    // 0.992, the spline's 1.016; Müller's spiky gradient's 0.94 is why it has one).
    for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        let k = kind.build(H);
        let dx = H / kind.default_support_factor();
        let volume = (dx * dx) as f64;
        let reach = kind.default_support_factor().ceil() as i32;
        let density = volume * (k.value_r2(0.0) as f64)
            + lattice_sum(dx, reach, |r| {
                volume * k.value_r2(r.length_squared()) as f64
            });
        let moment = lattice_sum(dx, reach, |r| {
            -volume * (r.x * k.grad_over_r(r.length()) * r.x) as f64
        });
        assert!((density - 1.0).abs() < 0.02, "{kind}: Σ V W = {density}");
        assert!(
            (moment - 1.0).abs() < 0.02,
            "{kind}: the gradient's moment {moment}"
        );
    }
}

#[test]
fn every_kernels_laplacian_is_exact_for_a_quadratic_field_on_the_lattice() {
    // ∇²(x² + y²) = 4: the viscous operator on a field it must get right. Morris's form, not
    // Müller's analytic Laplacian of the viscosity kernel (7% high on this lattice).
    use wide::f32x8;
    for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        let kernels = kind.build(H);
        let dx = H / kind.default_support_factor();
        let volume = (dx * dx) as f64;
        let reach = kind.default_support_factor().ceil() as i32;
        let laplacian = with_kernel!(&kernels, |k| {
            lattice_sum(dx, reach, |r| {
                let (r2, len) = (f32x8::splat(r.length_squared()), f32x8::splat(r.length()));
                let weight = k.laplacian_lanes(len, r2).to_array()[0] as f64;
                volume * r.length_squared() as f64 * weight
            })
        });
        assert!(
            (laplacian / 4.0 - 1.0).abs() < 0.05,
            "{kind}: ∇²(x² + y²) = {laplacian}"
        );
    }
}
