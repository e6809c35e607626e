//! Dynamics of the 2-DOF CKCM, (46)-(51), with the printed typos repaired.
//!
//! The repairs (each argued in docs/reproduction.md):
//! 1. v′ in the denominator of G1 (49) is v.
//! 2. v in (51) is the root of (4): v = √(4d²q1² − (q1² − q2² + d²)²) = 2d|y|. As printed,
//!    √(4d²q1² − v1) is not even dimensionally consistent.
//! 3. v1 = q2² − q1² + d² (= 2d(d − x)) as printed, but v2 = q1² − q2² + d² (= 2dx), its
//!    mirror image; (51) prints v1 = v2.
//! 4. G2 is the mirror image of G1 (swap 1 ↔ 2, x ↔ d − x): the m1 term ends in
//!    −q1 l_s v², not −q2 l_s v². With 1-4, G = ∇U for the legs' potential energy U
//!    ([`ModelParams::potential`]), which the tests check numerically.
//! 5. C as printed, m l_s (q2 − q1)/(3v) off the diagonal, makes C q̇ a momentum (kg·m/s),
//!    not a force: the positions q2 − q1 lost their dots. We use m l_s (q̇2 − q̇1)/(3v), so
//!    C q̇ is quadratic in velocity and in newtons.
//! 6. Joints are prismatic: forces in N; Table 1's friction units read as N·s/m and N.

use ckcm_control::FieldErrors;

use serde::{Deserialize, Serialize};

use crate::{Mat2, Vec2};

/// The physical parameters of Table 1 (all configurable; a missing field takes Table 1's
/// value).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelParams {
    /// m: mass of each leg's fixed part, kg (Table 1: "link's total mass").
    pub m_kg: f64,
    /// m1: mass of each leg's moving part, kg.
    pub m1_kg: f64,
    /// d: distance between the pivots, m.
    pub d_m: f64,
    /// l_s: length of each leg's fixed part, m.
    pub ls_m: f64,
    /// F_V1, F_V2: viscous friction, N·s/m.
    pub viscous_n_s_per_m: [f64; 2],
    /// F_C1, F_C2: Coulomb friction, N.
    pub coulomb_n: [f64; 2],
    /// g, m/s².
    pub g_m_s2: f64,
}

impl Default for ModelParams {
    /// Table 1.
    fn default() -> Self {
        ModelParams {
            m_kg: 4.91,
            m1_kg: 0.59,
            d_m: 0.74,
            ls_m: 0.26,
            viscous_n_s_per_m: [5.0, 5.0],
            coulomb_n: [5.0, 5.0],
            g_m_s2: 9.81,
        }
    }
}

/// The terms of (46) at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicsTerms {
    /// M(q), kg.
    pub mass: Mat2,
    /// C(q, q̇) q̇, N.
    pub coriolis: Vec2,
    /// G(q), N.
    pub gravity: Vec2,
    /// F(q̇), N.
    pub friction: Vec2,
}

impl ModelParams {
    /// Every rule these parameters break, as (field, rule) pairs.
    pub fn validate(&self) -> FieldErrors {
        let mut errors = FieldErrors::none();
        let mut positive = |field: &str, v: f64| {
            if !(v.is_finite() && v > 0.0) {
                errors.push(field.to_owned(), format!("must be finite and > 0, got {v}"));
            }
        };
        positive("m_kg", self.m_kg);
        positive("m1_kg", self.m1_kg);
        positive("d_m", self.d_m);
        positive("ls_m", self.ls_m);
        positive("g_m_s2", self.g_m_s2);
        for i in 0..2 {
            for (name, v) in [
                ("viscous_n_s_per_m", self.viscous_n_s_per_m[i]),
                ("coulomb_n", self.coulomb_n[i]),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    errors.push(
                        format!("{name}[{i}]"),
                        format!("must be finite and ≥ 0, got {v}"),
                    );
                }
            }
        }
        errors
    }

    /// The same mechanism with both masses scaled by `factor` (payload or model mismatch).
    pub fn with_mass_scale(&self, factor: f64) -> ModelParams {
        ModelParams {
            m_kg: self.m_kg * factor,
            m1_kg: self.m1_kg * factor,
            ..*self
        }
    }

    /// v of (51), repaired: the root of (4), √(4d²q1² − (q1² − q2² + d²)²) = 2d|y|, m².
    #[inline]
    pub fn v(&self, q: &Vec2) -> f64 {
        let d = self.d_m;
        let w = q.x * q.x - q.y * q.y + d * d;
        (4.0 * d * d * q.x * q.x - w * w).sqrt()
    }

    /// The legs' gravitational potential energy U(q), J, whose gradient G is: each leg is a
    /// fixed part of mass m centred l_s/2 from its pivot and a moving part of mass m1
    /// between l_s and q_i (centred (l_s + q_i)/2 from the pivot), along the leg.
    pub fn potential(&self, q: &Vec2) -> f64 {
        // The end-effector height y = −v/(2d) sets each leg's direction: the height of a
        // point at distance r along leg i is r·y/q_i.
        let y = -self.v(q) / (2.0 * self.d_m);
        let leg = |qi: f64| {
            let fixed = self.m_kg * 0.5 * self.ls_m;
            let moving = self.m1_kg * 0.5 * (self.ls_m + qi);
            (fixed + moving) * y / qi
        };
        self.g_m_s2 * (leg(q.x) + leg(q.y))
    }

    /// The dynamics with their constant factors worked out once.
    pub fn dynamics(&self) -> Dynamics {
        Dynamics {
            params: *self,
            m1g: self.m1_kg * self.g_m_s2,
            mgls: self.m_kg * self.g_m_s2 * self.ls_m,
            mls_over_3: self.m_kg * self.ls_m / 3.0,
            inv_m1: 1.0 / self.m1_kg,
            d_sq: self.d_m * self.d_m,
        }
    }
}

/// The dynamics (46)-(51) of one set of [`ModelParams`], repaired as listed in the module
/// documentation. Every term shares one square root and one division per evaluation:
/// the integrator calls [`Dynamics::acceleration`] 40 times per control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    params: ModelParams,
    m1g: f64,
    mgls: f64,
    mls_over_3: f64,
    inv_m1: f64,
    d_sq: f64,
}

/// The state-dependent pieces that G and C share.
struct Shared {
    v: f64,
    /// 1 / (4 d q1² q2² v).
    inv: f64,
}

impl Dynamics {
    /// The parameters these dynamics were built from.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    #[inline]
    fn shared(&self, q: &Vec2) -> Shared {
        let (q1, q2) = (q.x, q.y);
        let w = q1 * q1 - q2 * q2 + self.d_sq;
        let v = (4.0 * self.d_sq * q1 * q1 - w * w).sqrt();
        Shared {
            v,
            inv: 1.0 / (4.0 * self.params.d_m * q1 * q1 * q2 * q2 * v),
        }
    }

    /// M(q) of (48).
    #[inline]
    pub fn mass_matrix(&self) -> Mat2 {
        Mat2::new(self.params.m1_kg, 0.0, 0.0, self.params.m1_kg)
    }

    #[inline]
    fn coriolis_entry(&self, q: &Vec2, q_dot: &Vec2, sh: &Shared) -> f64 {
        // m l_s (q̇2 − q̇1) / (3v), with 1/v = 4 d q1² q2² · inv.
        let (q1, q2) = (q.x, q.y);
        self.mls_over_3 * (q_dot.y - q_dot.x) * 4.0 * self.params.d_m * q1 * q1 * q2 * q2 * sh.inv
    }

    /// C(q, q̇) of (48), repaired: off-diagonal m l_s (q̇2 − q̇1)/(3v).
    #[inline]
    pub fn coriolis_matrix(&self, q: &Vec2, q_dot: &Vec2) -> Mat2 {
        let c = self.coriolis_entry(q, q_dot, &self.shared(q));
        Mat2::new(0.0, c, c, 0.0)
    }

    #[inline]
    fn gravity_with(&self, q: &Vec2, sh: &Shared) -> Vec2 {
        let (q1, q2) = (q.x, q.y);
        let ls = self.params.ls_m;
        let v_sq = sh.v * sh.v;
        let v1 = q2 * q2 - q1 * q1 + self.d_sq;
        let v2 = q1 * q1 - q2 * q2 + self.d_sq;
        let span = q1 * ls + q2 * ls + 2.0 * q1 * q2;
        let sum = q1 + q2;
        let num1 = -self.m1g * (2.0 * v1 * q1 * q1 * span - q2 * ls * v_sq)
            - self.mgls * (2.0 * q1 * q1 * v1 * sum - q2 * v_sq);
        let num2 = -self.m1g * (2.0 * v2 * q2 * q2 * span - q1 * ls * v_sq)
            - self.mgls * (2.0 * q2 * q2 * v2 * sum - q1 * v_sq);
        // G1 = num1 / (4 d q1² q2 v), G2 = num2 / (4 d q2² q1 v).
        Vec2::new(num1 * q2 * sh.inv, num2 * q1 * sh.inv)
    }

    /// G(q) of (49), repaired (v′ = v, v the root of (4), v2 the mirror of v1, G2 the
    /// mirror of G1), N.
    #[inline]
    pub fn gravity(&self, q: &Vec2) -> Vec2 {
        self.gravity_with(q, &self.shared(q))
    }

    /// F(q̇) of (50): viscous plus Coulomb friction, with sign(0) = 0.
    #[inline]
    pub fn friction(&self, q_dot: &Vec2) -> Vec2 {
        let p = &self.params;
        Vec2::new(
            p.viscous_n_s_per_m[0] * q_dot.x + p.coulomb_n[0] * sign(q_dot.x),
            p.viscous_n_s_per_m[1] * q_dot.y + p.coulomb_n[1] * sign(q_dot.y),
        )
    }

    /// Every term of (46) at (q, q̇).
    #[inline]
    pub fn terms(&self, q: &Vec2, q_dot: &Vec2) -> DynamicsTerms {
        let sh = self.shared(q);
        let c = self.coriolis_entry(q, q_dot, &sh);
        DynamicsTerms {
            mass: self.mass_matrix(),
            coriolis: Vec2::new(c * q_dot.y, c * q_dot.x),
            gravity: self.gravity_with(q, &sh),
            friction: self.friction(q_dot),
        }
    }

    /// q̈ from (31): M⁻¹ (τ − C q̇ − G − F − τ_d). M is diagonal, so no solve is needed.
    ///
    /// This is the integrator's inner loop (40 calls per control period), so it is
    /// written out in scalars with the shared factors hoisted; it computes exactly the
    /// terms of [`Dynamics::terms`], which the tests check.
    #[inline]
    pub fn acceleration(&self, q: &Vec2, q_dot: &Vec2, force: &Vec2, tau_d: &Vec2) -> Vec2 {
        let p = &self.params;
        let (q1, q2) = (q.x, q.y);
        let (q1_sq, q2_sq) = (q1 * q1, q2 * q2);
        let v2 = q1_sq - q2_sq + self.d_sq;
        let v1 = 2.0 * self.d_sq - v2;
        let v_sq = 4.0 * self.d_sq * q1_sq - v2 * v2;
        let q1q2_sq = q1_sq * q2_sq;
        // 1/(4d q1² q2² v) as v/(4d q1² q2² v²): the square root and the division then run
        // side by side instead of one after the other (the RK4 stages are a serial chain,
        // so this latency is the integrator's speed).
        let inv = v_sq.sqrt() / (4.0 * p.d_m * q1q2_sq * v_sq);
        let ls = p.ls_m;
        let span = (q1 + q2) * ls + 2.0 * q1 * q2;
        let sum = q1 + q2;
        let g1 = -self.m1g * (2.0 * v1 * q1_sq * span - q2 * ls * v_sq)
            - self.mgls * (2.0 * q1_sq * v1 * sum - q2 * v_sq);
        let g2 = -self.m1g * (2.0 * v2 * q2_sq * span - q1 * ls * v_sq)
            - self.mgls * (2.0 * q2_sq * v2 * sum - q1 * v_sq);
        let f1 = p.viscous_n_s_per_m[0] * q_dot.x + p.coulomb_n[0] * sign(q_dot.x);
        let f2 = p.viscous_n_s_per_m[1] * q_dot.y + p.coulomb_n[1] * sign(q_dot.y);
        // C q̇ + G = inv · (c_num q̇_swapped + (g1 q2, g2 q1)), with the C entry
        // c = c_num · inv. Everything but the final product by inv is ready before the
        // square root and the division finish.
        let c_num = self.mls_over_3 * (q_dot.y - q_dot.x) * 4.0 * p.d_m * q1q2_sq;
        let base_1 = (force.x - f1 - tau_d.x) * self.inv_m1;
        let base_2 = (force.y - f2 - tau_d.y) * self.inv_m1;
        let rest_1 = (c_num * q_dot.y + g1 * q2) * self.inv_m1;
        let rest_2 = (c_num * q_dot.x + g2 * q1) * self.inv_m1;
        Vec2::new(base_1 - inv * rest_1, base_2 - inv * rest_2)
    }

    /// H of (7) at (q, q̇) with q̈ the true acceleration under `force`: the terms are
    /// evaluated once for both.
    #[inline]
    pub fn lumped_under_force(
        &self,
        q: &Vec2,
        q_dot: &Vec2,
        force: &Vec2,
        mbar: &Vec2,
        tau_d: &Vec2,
    ) -> Vec2 {
        let t = self.terms(q, q_dot);
        let rest = t.coriolis + t.gravity + t.friction + tau_d;
        let q_ddot = (force - rest) * self.inv_m1;
        (t.mass - Mat2::from_diagonal(mbar)) * q_ddot + rest
    }

    /// H(q, q̇, q̈) of (7) for a constant diagonal `mbar`:
    /// (M − M̄) q̈ + C q̇ + G + F + τ_d.
    #[inline]
    pub fn lumped(&self, q: &Vec2, q_dot: &Vec2, q_ddot: &Vec2, mbar: &Vec2, tau_d: &Vec2) -> Vec2 {
        let t = self.terms(q, q_dot);
        (t.mass - Mat2::from_diagonal(mbar)) * q_ddot + t.coriolis + t.gravity + t.friction + tau_d
    }
}

#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Kinematics, LegLimits};

    fn grid() -> Vec<Vec2> {
        let k = Kinematics::new(0.74, LegLimits::default());
        let mut out = Vec::new();
        for i in 0..=12 {
            for j in 0..=12 {
                let p = Vec2::new(0.05 + 0.64 * i as f64 / 12.0, -0.15 - 0.6 * j as f64 / 12.0);
                if k.check_point(&p).is_ok() {
                    out.push(k.inverse(&p));
                }
            }
        }
        out
    }

    #[test]
    fn repaired_v_is_twice_d_times_depth() {
        let model = ModelParams::default();
        let k = Kinematics::new(model.d_m, LegLimits::default());
        let p = Vec2::new(0.3683, -0.4183);
        let v = model.v(&k.inverse(&p));
        assert!((v - 2.0 * model.d_m * 0.4183).abs() < 1e-12);
        // The C entry uses the same v: m l_s (q̇2 − q̇1)/(3v).
        let qd = Vec2::new(0.1, -0.3);
        let c = model.dynamics().coriolis_matrix(&k.inverse(&p), &qd);
        assert!((c[(0, 1)] - model.m_kg * model.ls_m * (-0.4) / (3.0 * v)).abs() < 1e-12);
        assert_eq!(c[(0, 0)], 0.0);
    }

    #[test]
    fn repaired_gravity_is_the_gradient_of_the_potential() {
        let model = ModelParams::default();
        let dynamics = model.dynamics();
        let h = 1e-6;
        let points = grid();
        assert!(points.len() > 80);
        for q in points {
            let g = dynamics.gravity(&q);
            for i in 0..2 {
                let mut dq = Vec2::zeros();
                dq[i] = h;
                let fd = (model.potential(&(q + dq)) - model.potential(&(q - dq))) / (2.0 * h);
                let tol = 1e-6 * (1.0 + g[i].abs());
                assert!(
                    (g[i] - fd).abs() < tol,
                    "G[{i}] at {q:?}: {} vs ∂U = {fd}",
                    g[i]
                );
            }
        }
    }

    /// (49) typed in as printed, with only the repairs applied, term by term.
    fn printed_g_repaired(p: &ModelParams, q: &Vec2) -> Vec2 {
        let (q1, q2, d, ls, m, m1, g) = (q.x, q.y, p.d_m, p.ls_m, p.m_kg, p.m1_kg, p.g_m_s2);
        let v1 = q2 * q2 - q1 * q1 + d * d;
        let v2 = q1 * q1 - q2 * q2 + d * d; // repair 3: (51) prints v2 = v1
        let v = (4.0 * d * d * q1 * q1 - v2 * v2).sqrt(); // repair 2: the root of (4)
        let g1 = (-m1
            * g
            * (2.0 * v1 * q1 * q1 * (q1 * ls + q2 * ls + 2.0 * q1 * q2) - q2 * ls * v * v)
            - m * g * ls * (2.0 * q1 * q1 * v1 * (q1 + q2) - q2 * v * v))
            / (4.0 * d * q1 * q1 * q2 * v); // repair 1: v′ = v
        let g2 = (-m1 * g * (2.0 * v2 * q2 * q2 * (q1 * ls + q2 * ls + 2.0 * q1 * q2) - q1 * ls * v * v) // repair 4: q1 l_s v²
            - m * g * ls * (2.0 * q2 * q2 * v2 * (q1 + q2) - q1 * v * v))
            / (4.0 * d * q2 * q2 * q1 * v);
        Vec2::new(g1, g2)
    }

    #[test]
    fn fast_gravity_equals_the_repaired_printed_formula() {
        let model = ModelParams::default();
        let dynamics = model.dynamics();
        for q in grid() {
            let want = printed_g_repaired(&model, &q);
            assert!(
                (dynamics.gravity(&q) - want).norm() < 1e-12 * (1.0 + want.norm()),
                "{q:?}"
            );
        }
    }

    #[test]
    fn gravity_mirrors_under_swapping_the_legs() {
        let model = ModelParams::default().dynamics();
        for q in grid() {
            let g = model.gravity(&q);
            let swapped = model.gravity(&Vec2::new(q.y, q.x));
            assert!((g.x - swapped.y).abs() < 1e-12 * (1.0 + g.x.abs()));
            assert!((g.y - swapped.x).abs() < 1e-12 * (1.0 + g.y.abs()));
        }
    }

    #[test]
    fn holding_force_at_the_paper_centre_is_about_eleven_newtons_per_leg() {
        let model = ModelParams::default();
        let k = Kinematics::new(model.d_m, LegLimits::default());
        let g = model
            .dynamics()
            .gravity(&k.inverse(&Vec2::new(0.3683, -0.4183)));
        // Gravity pulls the end-effector down, i.e. lengthens the legs: G < 0.
        for gi in g.iter() {
            assert!(*gi < -8.0 && *gi > -14.0, "G = {g:?}");
        }
    }

    #[test]
    fn coriolis_force_is_quadratic_in_velocity() {
        let model = ModelParams::default().dynamics();
        let q = Vec2::new(0.55, 0.58);
        let qd = Vec2::new(0.1, -0.2);
        let c1 = model.coriolis_matrix(&q, &qd) * qd;
        let c2 = model.coriolis_matrix(&q, &(qd * 3.0)) * (qd * 3.0);
        assert!((c2 - c1 * 9.0).norm() < 1e-12);
        assert_eq!(
            model.coriolis_matrix(&q, &Vec2::new(0.2, 0.2)) * Vec2::new(0.2, 0.2),
            Vec2::zeros()
        );
    }

    #[test]
    fn friction_has_sign_of_zero_equal_zero() {
        let model = ModelParams::default().dynamics();
        assert_eq!(model.friction(&Vec2::zeros()), Vec2::zeros());
        assert_eq!(model.friction(&Vec2::new(0.1, -0.2)), Vec2::new(5.5, -6.0));
    }

    #[test]
    fn lumped_dynamics_closes_equation_six() {
        // (6): M̄ q̈ + H = τ for the true acceleration q̈ under τ.
        let model = ModelParams::default().dynamics();
        let (q, qd, tau, tau_d) = (
            Vec2::new(0.55, 0.58),
            Vec2::new(0.1, -0.2),
            Vec2::new(-3.0, 4.0),
            Vec2::new(0.5, -0.25),
        );
        let mbar = Vec2::new(0.1, 0.1);
        let qdd = model.acceleration(&q, &qd, &tau, &tau_d);
        let h = model.lumped(&q, &qd, &qdd, &mbar, &tau_d);
        assert!((mbar.component_mul(&qdd) + h - tau).norm() < 1e-12);
        assert!((model.lumped_under_force(&q, &qd, &tau, &mbar, &tau_d) - h).norm() < 1e-12);
    }

    #[test]
    fn fused_acceleration_equals_the_sum_of_the_terms() {
        let model = ModelParams::default().dynamics();
        for q in grid() {
            for qd in [Vec2::new(0.1, -0.2), Vec2::zeros(), Vec2::new(-0.3, 0.0)] {
                let (tau, tau_d) = (Vec2::new(-3.0, 4.0), Vec2::new(0.5, -0.25));
                let t = model.terms(&q, &qd);
                let want = (tau - t.coriolis - t.gravity - t.friction - tau_d) / 0.59;
                let got = model.acceleration(&q, &qd, &tau, &tau_d);
                assert!(
                    (got - want).norm() < 1e-9 * (1.0 + want.norm()),
                    "{q:?} {qd:?}"
                );
            }
        }
    }

    #[test]
    fn validation_names_fields() {
        let bad = ModelParams {
            m1_kg: -1.0,
            coulomb_n: [5.0, f64::NAN],
            ..ModelParams::default()
        };
        let errors = bad.validate();
        assert_eq!(errors.len(), 2);
        assert_eq!(errors[0].field, "m1_kg");
        assert_eq!(errors[1].field, "coulomb_n[1]");
        assert!(ModelParams::default().validate().is_empty());
    }
}
