//! The generated pinion flank: the envelope of the tool surface in the generating motion.
//!
//! A tool surface r_t(s, θ) (cutter cone, `cutter.rs`) is carried by a generating body
//! (the cradle, or the gear itself) turning by ψ about its axis A_c; the work turns by
//! m·ψ about its axis A_w (m the ratio of roll ω_w/ω_c). In the fixed generation frame
//! at generating angle ψ the tool point is q = M_c(ψ)·r_t. The generated surface is
//! (Litvin & Fuentes 2004, §6.1 and eqs. (21.4.x) for the pinion; Litvin & Zhang, NASA
//! CR-4342, 1991, eqs. (2.1)–(2.3)):
//!
//!   r_w(s, θ, ψ) = M_w(−m ψ)·q(s, θ, ψ),   f(s, θ, ψ) = n_q · v^(c,w) = 0,
//!
//! with the relative velocity of tool and work at q (unit cradle rate)
//! v^(c,w) = a_c × (q − O_c) − m·a_w × (q − O_w): the equation of meshing. The residual
//! reported is dimensionless, f̂ = n·v / |a_c × (q − O_c)| (the cosine of the angle between
//! the relative velocity and the tangent plane, scaled by |v|/|v_c|).
//!
//! For given (s, ψ), θ is found from f = 0 by a scalar Newton iteration.

use super::cutter::Blade;
use super::machine::{Axis, Frame, V3};

/// The generating motion of a pinion flank: tool, generating body, work and ratio of roll.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Generator {
    /// The tool's blade.
    pub(crate) blade: Blade,
    /// Tool (cutter) frame in the generation frame at ψ = 0.
    pub tool: Frame,
    /// Generating body's axis (cradle or gear), positive sense of ψ.
    pub cradle: Axis,
    /// Work axis; the work turns by `ratio`·ψ about it.
    pub work: Axis,
    /// Ratio of roll m = ω_w / ω_c.
    pub ratio: f64,
    /// Work body frame in the generation frame at ψ = 0.
    pub work_frame: Frame,
    /// +1 or −1: turns the tool normal into the generated tooth's outward normal.
    pub out_sign: f64,
}

/// A generated surface point with the data the tests and the TCA need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneratedPoint {
    /// Point in the work body frame, m.
    pub r: V3,
    /// Unit outward normal in the work body frame.
    pub n: V3,
    /// Dimensionless meshing residual f̂.
    pub residual: f64,
}

impl Generator {
    /// Tool point and normal in the generation frame at generating angle ψ.
    fn tool_at(&self, s: f64, theta: f64, psi: f64) -> (V3, V3) {
        let m = self.cradle.motion(psi);
        let p = m.point(&self.tool.point(&self.blade.point(s, theta)));
        let n = m.vector(&self.tool.vector(&self.blade.normal(theta)));
        (p, n)
    }
    /// Dimensionless meshing function f̂(s, θ, ψ).
    pub fn meshing(&self, s: f64, theta: f64, psi: f64) -> f64 {
        let (q, n) = self.tool_at(s, theta, psi);
        let vc = self.cradle.velocity(&q);
        let v = vc - self.ratio * self.work.velocity(&q);
        n.dot(&v) / vc.norm().max(1e-300)
    }
    /// Point and outward unit normal in the work body frame (f need not vanish).
    pub fn point(&self, s: f64, theta: f64, psi: f64) -> GeneratedPoint {
        let (q, n) = self.tool_at(s, theta, psi);
        let back = self.work_frame.inverse().then(&self.work.motion(-self.ratio * psi));
        GeneratedPoint { r: back.point(&q), n: back.vector(&n) * self.out_sign, residual: self.meshing(s, theta, psi) }
    }
    /// Solves f(s, θ, ψ) = 0 for θ near `theta0`; returns (θ, iterations).
    pub fn solve_theta(&self, s: f64, psi: f64, theta0: f64) -> Option<(f64, usize)> {
        let mut th = theta0;
        let h = 1e-7;
        for it in 1..=50 {
            let f = self.meshing(s, th, psi);
            let d = (self.meshing(s, th + h, psi) - self.meshing(s, th - h, psi)) / (2.0 * h);
            if !d.is_finite() || d.abs() < 1e-14 {
                return None;
            }
            let step = f / d;
            th -= step.clamp(-0.2, 0.2);
            if step.abs() < 1e-15 {
                return Some((th, it));
            }
            if it > 3 && step.abs() < 1e-13 && self.meshing(s, th, psi).abs() < 1e-14 {
                return Some((th, it));
            }
        }
        if self.meshing(s, th, psi).abs() < 1e-12 {
            Some((th, 50))
        } else {
            None
        }
    }
    /// Solves f = 0 for ψ at fixed (s, θ) near `psi0`.
    pub fn solve_psi(&self, s: f64, theta: f64, psi0: f64) -> Option<f64> {
        let mut psi = psi0;
        let h = 1e-7;
        for _ in 0..60 {
            let f = self.meshing(s, theta, psi);
            let d = (self.meshing(s, theta, psi + h) - self.meshing(s, theta, psi - h)) / (2.0 * h);
            if !d.is_finite() || d.abs() < 1e-14 {
                return None;
            }
            let step = (f / d).clamp(-0.2, 0.2);
            psi -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        (self.meshing(s, theta, psi).abs() < 1e-12).then_some(psi)
    }
}
