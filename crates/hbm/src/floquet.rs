//! Stability of periodic solutions by Floquet multipliers: the monodromy matrix (the
//! derivative of the one-period flow map) by forward differences of time integrations
//! with the crate's own hybrid integrator ([`hypoid_model::integrator`]), which
//! locates every contact switch.
//!
//! Why differences of the flow rather than the variational equations: the mesh force
//! jumps at re-contact (the damping force cm·ṡ appears at once), so the variational
//! equations would need saltation matrices at each switch; the integrated flow map
//! already contains them, and its derivative by differences is exact to the
//! integration and difference errors. Forward differences (N + 1 integrations of one
//! period, half the cost of central ones) suffice because the model is piecewise linear
//! in the state: the only second-order effect of a perturbation is through the switch
//! times. The perturbation is 1e-4 of each state's scale with tolerances 1e-9, so the
//! integration noise is ~1e-5 in the multipliers; a linear system's multipliers are
//! reproduced to 1e-7 in the tests. The periodic orbit is started from the harmonic
//! balance solution at τ = 0.
//!
//! A solution is asymptotically stable when every multiplier lies inside the unit
//! circle. Along a branch, a multiplier leaving through +1 is a fold, through −1 a
//! period doubling, as a complex pair a Neimark–Sacker bifurcation (Seydel 2010, §7.4).

use nalgebra::{Complex, SMatrix, SVector};

use hypoid_model::integrator::{HybridOde, Integrator, SolverError, StepControl};

/// Floquet multipliers of one periodic solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Floquet {
    /// The eigenvalues μ of the monodromy matrix.
    pub multipliers: Vec<Complex<f64>>,
}

/// Multipliers beyond 1 + this are taken as unstable (a margin for the difference
/// error; a multiplier this close to 1 is at a bifurcation anyway).
pub const STABILITY_MARGIN: f64 = 1e-3;

impl Floquet {
    /// Largest |μ|.
    pub fn max_modulus(&self) -> f64 {
        self.multipliers.iter().map(|m| m.norm()).fold(0.0, f64::max)
    }
    /// Stable: no |μ| beyond 1 + [`STABILITY_MARGIN`].
    pub fn stable(&self) -> bool {
        self.max_modulus() <= 1.0 + STABILITY_MARGIN
    }
    /// The multiplier of largest modulus.
    pub fn critical(&self) -> Complex<f64> {
        self.multipliers.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or_default()
    }
    /// Multipliers outside the unit circle (with the margin).
    pub fn unstable_count(&self) -> usize {
        self.multipliers.iter().filter(|m| m.norm() > 1.0 + STABILITY_MARGIN).count()
    }
}

/// How a branch loses or gains stability between two neighbouring solutions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bifurcation {
    /// A real multiplier through +1 (saddle-node, turning point).
    Fold,
    /// A real multiplier through −1.
    PeriodDoubling,
    /// A complex pair through the unit circle.
    NeimarkSacker,
}

impl Bifurcation {
    /// Snake-case name ("fold", "period_doubling", "neimark_sacker"), as serialised.
    pub fn name(self) -> &'static str {
        match self {
            Bifurcation::Fold => "fold",
            Bifurcation::PeriodDoubling => "period_doubling",
            Bifurcation::NeimarkSacker => "neimark_sacker",
        }
    }
}

/// The kind of crossing between solutions `a` and `b` (None if the number of unstable
/// multipliers is the same): read from the critical multiplier of whichever of the two
/// has more unstable ones.
pub fn crossing(a: &Floquet, b: &Floquet) -> Option<Bifurcation> {
    let (na, nb) = (a.unstable_count(), b.unstable_count());
    if na == nb {
        return None;
    }
    let u = if nb > na { b } else { a };
    // The unstable multiplier nearest to the unit circle is the one that crossed.
    let m = u
        .multipliers
        .iter()
        .filter(|m| m.norm() > 1.0 + STABILITY_MARGIN)
        .min_by(|x, y| x.norm().total_cmp(&y.norm()))
        .copied()
        .unwrap_or_default();
    Some(if m.im.abs() > 1e-6 * m.norm() {
        Bifurcation::NeimarkSacker
    } else if m.re > 0.0 {
        Bifurcation::Fold
    } else {
        Bifurcation::PeriodDoubling
    })
}

/// One period of the flow from (t0, y0).
fn flow<const N: usize, S: HybridOde<N>>(
    sys: &S,
    t0: f64,
    y0: SVector<f64, N>,
    period: f64,
    control: StepControl,
) -> Result<SVector<f64, N>, SolverError> {
    let mode = sys.classify(t0, &y0);
    let mut it = Integrator::new(t0, y0, mode, control);
    it.advance(sys, t0 + period, |_, _, _, _| {})?;
    Ok(it.y)
}

/// A periodic orbit to test, and how: the state y0 at t0, the period (s), the
/// integrator settings, and the forward-difference perturbation `rel·scale[j]` on state j.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit<const N: usize> {
    /// Start time of the period, s (time unit of the system).
    pub t0: f64,
    /// State on the orbit at `t0`.
    pub y0: SVector<f64, N>,
    /// Period of the orbit, s (time unit of the system).
    pub period: f64,
    /// Integrator settings of the flow.
    pub control: StepControl,
    /// Scale of each state (its units): the perturbation of state j is `rel`·`scale[j]`.
    pub scale: SVector<f64, N>,
    /// Relative size of the forward-difference perturbation.
    pub rel: f64,
}

/// The monodromy matrix of an orbit by forward differences.
pub fn monodromy<const N: usize, S: HybridOde<N>>(sys: &S, o: &Orbit<N>) -> Result<SMatrix<f64, N, N>, SolverError> {
    let mut m = SMatrix::<f64, N, N>::zeros();
    let base = flow(sys, o.t0, o.y0, o.period, o.control)?;
    for j in 0..N {
        let h = o.rel * o.scale[j];
        let mut yp = o.y0;
        yp[j] += h;
        let col = (flow(sys, o.t0, yp, o.period, o.control)? - base) / h;
        m.set_column(j, &col);
    }
    Ok(m)
}

/// Floquet multipliers of an orbit.
pub fn multipliers<const N: usize, S: HybridOde<N>>(sys: &S, o: &Orbit<N>) -> Result<Floquet, SolverError> {
    Ok(Floquet { multipliers: eigenvalues(monodromy(sys, o)?) })
}

/// Eigenvalues of a small real matrix (via nalgebra's real Schur form).
pub fn eigenvalues<const N: usize>(m: SMatrix<f64, N, N>) -> Vec<Complex<f64>> {
    let d = nalgebra::DMatrix::from_fn(N, N, |i, j| m[(i, j)]);
    d.complex_eigenvalues().iter().copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// A damped linear oscillator forced at Ω: its multipliers are e^{λT} of the
    /// eigenvalues λ of the system matrix, independent of the forcing.
    struct Lin {
        w0: f64,
        zeta: f64,
        om: f64,
    }
    impl HybridOde<2> for Lin {
        type Mode = ();
        fn rhs(&self, t: f64, y: &Vector2<f64>, _: ()) -> Vector2<f64> {
            Vector2::new(y[1], -self.w0 * self.w0 * y[0] - 2.0 * self.zeta * self.w0 * y[1] + (self.om * t).cos())
        }
        fn guard(&self, _: f64, _: &Vector2<f64>, _: ()) -> f64 {
            f64::INFINITY
        }
        fn classify(&self, _: f64, _: &Vector2<f64>) {}
        fn abs_scale(&self) -> Vector2<f64> {
            Vector2::new(1.0, self.w0)
        }
    }

    #[test]
    fn multipliers_of_a_linear_oscillator() {
        let sys = Lin { w0: 2.0, zeta: 0.05, om: 1.3 };
        let period = std::f64::consts::TAU / sys.om;
        let control = StepControl { rtol: 1e-11, atol: 1e-13, h_max: 0.01, ..Default::default() };
        let orbit =
            Orbit { t0: 0.0, y0: Vector2::new(0.1, 0.0), period, control, scale: Vector2::new(1.0, 2.0), rel: 1e-5 };
        let f = multipliers(&sys, &orbit).expect("integration");
        let a = Matrix2::new(0.0, 1.0, -4.0, -0.2);
        let mut exact: Vec<Complex<f64>> = eigenvalues(a).iter().map(|l| (l * period).exp()).collect();
        let mut got = f.multipliers.clone();
        exact.sort_by(|x, y| x.im.total_cmp(&y.im));
        got.sort_by(|x, y| x.im.total_cmp(&y.im));
        for (e, g) in exact.iter().zip(&got) {
            assert!((e - g).norm() < 1e-7, "{e} vs {g}");
        }
        assert!(f.stable());
    }

    #[test]
    fn crossings_are_classified_by_the_critical_multiplier() {
        let fl = |v: &[(f64, f64)]| Floquet { multipliers: v.iter().map(|&(r, i)| Complex::new(r, i)).collect() };
        let stable = fl(&[(0.5, 0.0), (0.2, 0.1), (0.2, -0.1)]);
        assert_eq!(crossing(&stable, &fl(&[(1.2, 0.0), (0.2, 0.1), (0.2, -0.1)])), Some(Bifurcation::Fold));
        assert_eq!(crossing(&stable, &fl(&[(-1.1, 0.0), (0.2, 0.1), (0.2, -0.1)])), Some(Bifurcation::PeriodDoubling));
        assert_eq!(crossing(&fl(&[(0.5, 0.0), (0.7, 1.0), (0.7, -1.0)]), &stable), Some(Bifurcation::NeimarkSacker));
        assert_eq!(crossing(&stable, &stable), None);
    }
}
