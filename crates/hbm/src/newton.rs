//! Damped Newton on the condensed harmonic balance at a fixed frequency, and the same
//! for the arc-length corrector (one equation more).
//!
//! Why damped: the mesh force is piecewise linear with a jump (the damping force at
//! re-contact), so the residual is only piecewise smooth and a full Newton step can
//! overshoot a change of the contact pattern. The step is halved (at most 10 times)
//! until the residual's max-norm falls; the last, smallest, step is taken if none does
//! (a kink can block a strict decrease for one iteration). Divergence, a singular
//! Jacobian or no convergence within the iteration limit is an error, never a result.

use nalgebra::DVector;

use super::system::{Eval, Hb, HbError, Receptance};

/// Newton settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when max|residual| ≤ tol·z_scale.
    pub tol: f64,
    /// Most Newton iterations.
    pub(crate) max_iter: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings { tol: 1e-10, max_iter: 30 }
    }
}

/// A solver for one system: the discretisation and the last receptance (reused while
/// Ω does not change).
#[derive(Debug)]
pub struct Solver<'a> {
    /// The discretised balance.
    pub hb: Hb<'a>,
    /// Newton settings.
    pub(crate) newton: NewtonSettings,
    cache: Option<Receptance>,
}

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

impl<'a> Solver<'a> {
    /// A solver of `hb` with the Newton settings `newton`.
    pub fn new(hb: Hb<'a>, newton: NewtonSettings) -> Self {
        Solver { hb, newton, cache: None }
    }

    /// The receptance at Ω (cached).
    pub fn receptance(&mut self, omega: f64) -> Result<&Receptance, HbError> {
        let fresh = !matches!(&self.cache, Some(r) if r.omega == omega);
        if fresh {
            self.cache = Some(self.hb.receptance(omega)?);
        }
        match &self.cache {
            Some(r) => Ok(r),
            None => Err(HbError::Setup("receptance cache".into())),
        }
    }

    /// Residual (and Jacobian) at (Z, Ω).
    pub fn eval(&mut self, z: &DVector<f64>, omega: f64, jacobian: bool) -> Result<Eval, HbError> {
        self.receptance(omega)?;
        let rec = self.cache.take().ok_or_else(|| HbError::Setup("receptance cache".into()))?;
        let e = self.hb.eval(z, &rec, jacobian);
        self.cache = Some(rec);
        if !e.residual.iter().all(|v| v.is_finite()) {
            return Err(HbError::NonFinite { omega });
        }
        Ok(e)
    }

    /// ∂R/∂Ω by a forward difference (relative step 1e-7; R is smooth in Ω through the
    /// receptance and the rate terms, and this only steers the corrector and the
    /// tangent, not the converged solutions).
    pub fn d_omega(&mut self, z: &DVector<f64>, omega: f64) -> Result<DVector<f64>, HbError> {
        let h = 1e-7 * omega.abs().max(1e-12);
        let r0 = self.eval(z, omega, false)?.residual;
        let rp = self.hb.eval(z, &self.hb.receptance(omega + h)?, false).residual;
        Ok((rp - r0) / h)
    }

    /// Newton at fixed Ω from `z0`: the solution and the iterations it took.
    pub fn solve(&mut self, z0: &DVector<f64>, omega: f64) -> Result<(DVector<f64>, usize), HbError> {
        let scale = self.hb.sys.z_scale;
        let mut z = z0.clone();
        let mut e = self.eval(&z, omega, true)?;
        let mut norm = max_abs(&e.residual);
        for it in 0..=self.newton.max_iter {
            if norm <= self.newton.tol * scale {
                return Ok((z, it));
            }
            if it == self.newton.max_iter {
                break;
            }
            let j = e.jacobian.take().ok_or(HbError::SingularJacobian { omega })?;
            let dz = j.lu().solve(&(-&e.residual)).ok_or(HbError::SingularJacobian { omega })?;
            let mut lam = 1.0;
            let mut best = None;
            for _ in 0..10 {
                let zt = &z + &dz * lam;
                let et = self.eval(&zt, omega, false)?;
                let nt = max_abs(&et.residual);
                if nt < norm {
                    best = Some(zt);
                    break;
                }
                lam *= 0.5;
                best = Some(zt);
            }
            z = best.ok_or(HbError::NonFinite { omega })?;
            e = self.eval(&z, omega, true)?;
            norm = max_abs(&e.residual);
        }
        Err(HbError::NoConvergence { omega, residual: norm / scale, iterations: self.newton.max_iter })
    }
}
