//! The benchmark of NLvib (Krack & Gross, *Harmonic Balance for Nonlinear Vibration
//! Problems*, Springer 2019; github.com/maltekrack/NLvib,
//! `EXAMPLES/03_twoDOFoscillator_unilateralSpring/twoDOFoscillator_unilateralSpring.m`):
//! a chain of two unit masses, springs k = [0, 1, 1] (ground–mass 1, mass 1–mass 2,
//! mass 2–ground), dampers 0.03·k, force 0.1·cos Ωt on mass 2 and a unilateral spring
//! of stiffness 100 behind a gap of 1 on mass 1: f = 100·(q1 − 1) when q1 ≥ 1, else 0.
//! Nondimensional units. The example reports turning points, a period doubling and a
//! Neimark–Sacker bifurcation on the branch from Ω = 0.8 down to 0.5 (its header
//! comment and its three selected points: beyond the period doubling at the amplitude
//! peak, stable period-one solutions near Ω = 0.635, beyond the Neimark–Sacker
//! bifurcation near Ω = 0.6).
//!
//! As a [`LocalSystem`] for the harmonic balance, and as a [`HybridOde`] (contact or not)
//! for time integration of the same equations.

use nalgebra::{Complex, DMatrix, DVector, SVector};

use super::system::{At, LocalSystem, NonlinearLaw};
use hypoid_model::integrator::HybridOde;

/// The NLvib 2-DOF chain with a unilateral spring on mass 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnilateralChain {
    /// Masses 1 and 2.
    pub mass: [f64; 2],
    /// Spring stiffnesses: ground–1, 1–2, 2–ground.
    pub k: [f64; 3],
    /// Damping coefficients, in the order of `k`.
    pub d: [f64; 3],
    /// Cosine force amplitude on each mass.
    pub force: [f64; 2],
    /// Stiffness of the unilateral spring on mass 1.
    pub contact_stiffness: f64,
    /// Gap of the unilateral spring: it acts when q1 ≥ `gap`.
    pub gap: f64,
    /// Excitation frequency (for time integration).
    pub omega: f64,
}

impl UnilateralChain {
    /// NLvib's parameters.
    pub fn nlvib() -> Self {
        let k = [0.0, 1.0, 1.0];
        UnilateralChain {
            mass: [1.0, 1.0],
            k,
            d: k.map(|v| 0.03 * v),
            force: [0.0, 0.1],
            contact_stiffness: 100.0,
            gap: 1.0,
            omega: 0.8,
        }
    }

    fn matrix(c: &[f64; 3]) -> [[f64; 2]; 2] {
        [[c[0] + c[1], -c[1]], [-c[1], c[1] + c[2]]]
    }

    /// The harmonic balance description.
    pub fn local_system(&self) -> LocalSystem {
        let (k, d) = (Self::matrix(&self.k), Self::matrix(&self.d));
        let a = DMatrix::from_fn(2, 2, |i, j| -k[i][j] / self.mass[i]);
        let b = DMatrix::from_fn(2, 2, |i, j| -d[i][j] / self.mass[i]);
        let e1 = DVector::from_fn(2, |i, _| Complex::new(self.force[i] / self.mass[i], 0.0));
        LocalSystem {
            a,
            b,
            forcing: vec![DVector::zeros(2), e1],
            w: DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            bf: DMatrix::from_column_slice(2, 1, &[-1.0 / self.mass[0], 0.0]),
            kref: vec![0.0],
            cref: vec![0.0],
            offset: vec![vec![-self.gap]],
            law: Box::new(Unilateral { k: self.contact_stiffness }),
            z_scale: self.gap,
        }
    }
}

/// f = k·u for u ≥ 0, else 0 (NLvib's `unilateralSpring`, u = q1 − gap).
struct Unilateral {
    k: f64,
}

impl NonlinearLaw for Unilateral {
    fn eval(&self, _at: At, u: &[f64], _ud: &[f64], f: &mut [f64], dfdu: &mut [f64], dfdud: &mut [f64]) {
        let on = u[0] >= 0.0;
        f[0] = if on { self.k * u[0] } else { 0.0 };
        dfdu[0] = if on { self.k } else { 0.0 };
        dfdud[0] = 0.0;
    }
}

impl HybridOde<4> for UnilateralChain {
    /// In contact (q1 > gap).
    type Mode = bool;
    fn rhs(&self, t: f64, y: &SVector<f64, 4>, contact: bool) -> SVector<f64, 4> {
        let (k, d) = (Self::matrix(&self.k), Self::matrix(&self.d));
        let fc = if contact { self.contact_stiffness * (y[0] - self.gap) } else { 0.0 };
        let c = (self.omega * t).cos();
        let mut out = SVector::<f64, 4>::zeros();
        out[0] = y[2];
        out[1] = y[3];
        for i in 0..2 {
            let lin = k[i][0] * y[0] + k[i][1] * y[1] + d[i][0] * y[2] + d[i][1] * y[3];
            let nl = if i == 0 { fc } else { 0.0 };
            out[2 + i] = (self.force[i] * c - lin - nl) / self.mass[i];
        }
        out
    }
    fn guard(&self, _t: f64, y: &SVector<f64, 4>, contact: bool) -> f64 {
        if contact {
            y[0] - self.gap
        } else {
            self.gap - y[0]
        }
    }
    fn classify(&self, _t: f64, y: &SVector<f64, 4>) -> bool {
        y[0] > self.gap
    }
    fn abs_scale(&self) -> SVector<f64, 4> {
        SVector::<f64, 4>::repeat(1.0)
    }
}
