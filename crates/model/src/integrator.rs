//! Dormand–Prince 5(4) with dense output and event location, for hybrid (piecewise
//! smooth) systems such as a gear mesh with backlash.
//!
//! Why written here rather than taken from a crate: the Rust ODE crates we looked at
//! (`ode_solvers`' Dopri5/Dop853, `diffsol`) either store the solution in growing
//! vectors, have no event location, or re-evaluate the right-hand side through heap
//! closures. This solver must step without allocation (the node's real-time loop), stop
//! exactly at contact switches (the mesh force law changes branch there: stepping over a
//! switch costs both accuracy and step-size control), restart with the new branch, and
//! also run with a fixed step for hard real-time use. The pair is the one of Dormand &
//! Prince (1980) with Hairer's 4th-order continuous extension (Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.6); the paper used a 5/6th order pair (Verner's, IMSL DVERK),
//! of which this is the equally standard 5(4) sibling.
//!
//! A hybrid system has a discrete `Mode` (the contact state); within a mode its
//! right-hand side is smooth. `guard(t, y, mode)` is positive while the mode holds. After
//! each accepted step the guard is checked at the step's end and midpoint; a sign change
//! is located on the dense output by the Illinois method to `event_time_tol` and the
//! integration restarts at the located time in the mode given by `classify`.

use nalgebra::SVector;

/// A right-hand side with discrete modes and guards.
pub trait HybridOde<const N: usize> {
    /// The discrete mode (e.g. the contact state of the mesh).
    type Mode: Copy + PartialEq + std::fmt::Debug;
    /// dy/dt in the given mode.
    fn rhs(&self, t: f64, y: &SVector<f64, N>, mode: Self::Mode) -> SVector<f64, N>;
    /// Positive while `mode` holds; crossing to negative ends the mode. `f64::INFINITY`
    /// for a system without switches.
    fn guard(&self, t: f64, y: &SVector<f64, N>, mode: Self::Mode) -> f64;
    /// The mode the state belongs to (consistent with `guard`: guard(classify(y)) > 0
    /// away from boundaries).
    fn classify(&self, t: f64, y: &SVector<f64, N>) -> Self::Mode;
    /// Weights of the absolute tolerance per component (units of each state).
    fn abs_scale(&self) -> SVector<f64, N>;
}

/// Step control settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepControl {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance, multiplied per component by `HybridOde::abs_scale`.
    pub atol: f64,
    /// Largest step, s.
    pub h_max: f64,
    /// Smallest step before the solver gives up, s.
    pub h_min: f64,
    /// Some(h): fixed step of h seconds, no error control (real-time mode).
    pub fixed: Option<f64>,
    /// Tolerance of located event times, s.
    pub event_time_tol: f64,
}

impl Default for StepControl {
    fn default() -> Self {
        // `solver.*` of params/cheng_lim_2003.yaml (hypoid_config tests that they agree).
        StepControl { rtol: 1e-6, atol: 1e-11, h_max: 1e-4, h_min: 1e-13, fixed: None, event_time_tol: 1e-12 }
    }
}

/// Counters of the integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: u64,
    /// Steps rejected by the error control (and retried with a smaller step).
    pub rejected: u64,
    /// Located events (mode switches).
    pub events: u64,
}

/// Why integration stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// A step produced a state that is not finite.
    #[error("state not finite at t = {t} s")]
    NonFinite {
        /// End of the failed step, s.
        t: f64,
    },
    /// The error control asked for a step below `StepControl::h_min`.
    #[error("step size {h:e} s below the minimum at t = {t} s")]
    StepTooSmall {
        /// Time reached, s.
        t: f64,
        /// The step size asked for, s.
        h: f64,
    },
    /// Mode switches followed one another without the time advancing.
    #[error("more than {count} mode switches without progress at t = {t} s")]
    Chattering {
        /// Time reached, s.
        t: f64,
        /// Switches in a row without progress.
        count: u32,
    },
    /// The state left the range the model is valid in (a diverged solution).
    #[error("state left its physical range at t = {t} s: {what}")]
    OutOfRange {
        /// Time reached, s.
        t: f64,
        /// What left its range, with its value.
        what: String,
    },
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dense output of one step: y(t0 + θh) for θ in [0, 1].
#[derive(Debug, Clone, Copy)]
pub struct Dense<const N: usize> {
    /// Start of the step, s.
    pub(crate) t0: f64,
    /// Step size, s.
    pub(crate) h: f64,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> Dense<N> {
    /// State at time t (t within the step).
    #[inline]
    pub fn eval(&self, t: f64) -> SVector<f64, N> {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let [r1, r2, r3, r4, r5] = &self.r;
        r1 + (r2 + (r3 + (r4 + r5 * th1) * th) * th1) * th
    }
}

/// The integrator's state: time, state vector, mode, step size and FSAL derivative.
#[derive(Debug, Clone)]
pub struct Integrator<const N: usize, M> {
    /// Current time, s.
    pub t: f64,
    /// State at `t` (units of the system's states).
    pub y: SVector<f64, N>,
    /// Mode at `t`.
    pub(crate) mode: M,
    /// Step control settings.
    pub(crate) control: StepControl,
    /// Counters since construction.
    pub stats: Stats,
    h: f64,
    k1: Option<SVector<f64, N>>,
}

impl<const N: usize, M: Copy + PartialEq + std::fmt::Debug> Integrator<N, M> {
    /// Starts at time `t` (s) in state `y` and `mode`; the first step is the fixed step,
    /// or the smaller of `h_max` and 10 µs.
    pub fn new(t: f64, y: SVector<f64, N>, mode: M, control: StepControl) -> Self {
        let h = control.fixed.unwrap_or(control.h_max.min(1e-5));
        Integrator { t, y, mode, control, stats: Stats::default(), h, k1: None }
    }

    /// Forget the cached derivative: call after the right-hand side changed (new command).
    pub fn invalidate(&mut self) {
        self.k1 = None;
    }

    /// Replace the state (and mode) at the current time.
    pub fn reset_state(&mut self, y: SVector<f64, N>, mode: M) {
        self.y = y;
        self.mode = mode;
        self.k1 = None;
    }

    /// Integrate to `t_end`, calling `on_step` with each accepted piece of trajectory
    /// (its dense output, the interval it is valid on, and the mode) in time order.
    pub fn advance<S, F>(&mut self, sys: &S, t_end: f64, mut on_step: F) -> Result<(), SolverError>
    where
        S: HybridOde<N, Mode = M>,
        F: FnMut(&Dense<N>, f64, f64, M),
    {
        let mut stalled = 0u32;
        while self.t < t_end {
            let k1 = match self.k1 {
                Some(k) => k,
                None => sys.rhs(self.t, &self.y, self.mode),
            };
            let remaining = t_end - self.t;
            let h_prop = match self.control.fixed {
                Some(hf) => hf,
                None => self.h.min(self.control.h_max),
            };
            // Land exactly on t_end, and avoid leaving a sliver of a last step.
            let mut h = h_prop;
            if h >= remaining * (1.0 - 1e-12) {
                h = remaining;
            } else if h > 0.5 * remaining && self.control.fixed.is_none() {
                h = 0.5 * remaining;
            }
            let (y1, k7, err, dense) = self.try_step(sys, k1, h);
            if self.control.fixed.is_none() {
                if !err.is_finite() || err > 1.0 {
                    self.stats.rejected += 1;
                    let fac = if err.is_finite() { (0.9 * err.powf(-0.2)).clamp(0.1, 0.9) } else { 0.1 };
                    self.h = h * fac;
                    self.k1 = Some(k1);
                    if self.h < self.control.h_min {
                        return Err(SolverError::StepTooSmall { t: self.t, h: self.h });
                    }
                    continue;
                }
                let fac = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
                let h_new = (h * fac).min(self.control.h_max);
                // A step shortened to meet t_end says nothing against the proposed size.
                self.h = if h < h_prop { h_prop.max(h_new) } else { h_new };
            }
            if !y1.iter().all(|v| v.is_finite()) {
                return Err(SolverError::NonFinite { t: self.t + h });
            }
            self.stats.accepted += 1;
            let t0 = self.t;
            let t1 = if h == remaining { t_end } else { t0 + h };
            // Event check at the midpoint and the end of the step.
            let tm = t0 + 0.5 * h;
            let gm = sys.guard(tm, &dense.eval(tm), self.mode);
            let g1 = sys.guard(t1, &y1, self.mode);
            let hit = if gm < 0.0 {
                Some((t0, tm))
            } else if g1 < 0.0 {
                Some((tm, t1))
            } else {
                None
            };
            match hit {
                None => {
                    on_step(&dense, t0, t1, self.mode);
                    self.t = t1;
                    self.y = y1;
                    self.k1 = Some(k7);
                    stalled = 0;
                }
                Some((lo, hi)) => {
                    let (tl, th) = self.locate(sys, &dense, lo, hi);
                    on_step(&dense, t0, th, self.mode);
                    let y_ev = dense.eval(th);
                    let new_mode = sys.classify(th, &y_ev);
                    self.stats.events += 1;
                    if th - t0 <= self.control.event_time_tol * 4.0 || new_mode == self.mode {
                        stalled += 1;
                        if stalled > 50 {
                            return Err(SolverError::Chattering { t: self.t, count: stalled });
                        }
                    } else {
                        stalled = 0;
                    }
                    let _ = tl;
                    self.t = th;
                    self.y = y_ev;
                    self.mode = new_mode;
                    self.k1 = None;
                    if self.control.fixed.is_none() {
                        self.h = self.h.max(h * 0.25);
                    }
                }
            }
        }
        Ok(())
    }

    /// Illinois (modified regula falsi) on the guard along the dense output. Returns a
    /// bracket (tl, th) with guard(tl) ≥ 0 > guard(th), th − tl ≤ event_time_tol.
    fn locate<S: HybridOde<N, Mode = M>>(&self, sys: &S, d: &Dense<N>, mut a: f64, mut b: f64) -> (f64, f64) {
        let g = |t: f64| sys.guard(t, &d.eval(t), self.mode);
        let mut fa = g(a);
        let mut fb = g(b);
        if fa < 0.0 {
            // Guard already negative at the bracket start: nothing to refine.
            return (a, a);
        }
        let mut side = 0i8;
        for _ in 0..200 {
            if b - a <= self.control.event_time_tol {
                break;
            }
            let mut c = (a * fb - b * fa) / (fb - fa);
            if !c.is_finite() || c <= a || c >= b {
                c = 0.5 * (a + b);
            }
            let fc = g(c);
            if fc < 0.0 {
                b = c;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
        }
        (a, b)
    }

    #[inline]
    fn try_step<S: HybridOde<N, Mode = M>>(
        &mut self,
        sys: &S,
        k1: SVector<f64, N>,
        h: f64,
    ) -> (SVector<f64, N>, SVector<f64, N>, f64, Dense<N>) {
        let (t, y, m) = (self.t, self.y, self.mode);
        let k2 = sys.rhs(t + C2 * h, &(y + k1 * (A21 * h)), m);
        let k3 = sys.rhs(t + C3 * h, &(y + (k1 * A31 + k2 * A32) * h), m);
        let k4 = sys.rhs(t + C4 * h, &(y + (k1 * A41 + k2 * A42 + k3 * A43) * h), m);
        let k5 = sys.rhs(t + C5 * h, &(y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h), m);
        let k6 = sys.rhs(t + h, &(y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h), m);
        let y1 = y + (k1 * B1 + k3 * B3 + k4 * B4 + k5 * B5 + k6 * B6) * h;
        let k7 = sys.rhs(t + h, &y1, m);
        let err = if self.control.fixed.is_none() {
            let e = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
            let scale = sys.abs_scale();
            let mut sum = 0.0;
            for i in 0..N {
                let sc = self.control.atol * scale[i] + self.control.rtol * y[i].abs().max(y1[i].abs());
                let r = e[i] / sc;
                sum += r * r;
            }
            (sum / N as f64).sqrt()
        } else {
            0.0
        };
        let r2 = y1 - y;
        let r3 = k1 * h - r2;
        let r4 = r2 - k7 * h - r3;
        let r5 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h;
        (y1, k7, err, Dense { t0: t, h, r: [y, r2, r3, r4, r5] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Undamped oscillator ẍ = −ω²x, no modes.
    struct Osc {
        w: f64,
    }
    impl HybridOde<2> for Osc {
        type Mode = ();
        fn rhs(&self, _t: f64, y: &Vector2<f64>, _m: ()) -> Vector2<f64> {
            Vector2::new(y[1], -self.w * self.w * y[0])
        }
        fn guard(&self, _: f64, _: &Vector2<f64>, _: ()) -> f64 {
            f64::INFINITY
        }
        fn classify(&self, _: f64, _: &Vector2<f64>) {}
        fn abs_scale(&self) -> Vector2<f64> {
            Vector2::new(1.0, self.w)
        }
    }

    fn run_osc(control: StepControl, periods: f64) -> (f64, Stats, Vector2<f64>) {
        let w = 2.0 * std::f64::consts::PI;
        let sys = Osc { w };
        let mut it = Integrator::new(0.0, Vector2::new(1.0, 0.0), (), control);
        it.advance(&sys, periods, |_, _, _, _| {}).unwrap();
        let exact = Vector2::new((w * periods).cos(), -w * (w * periods).sin());
        ((it.y - exact).norm(), it.stats, it.y)
    }

    #[test]
    fn fixed_step_error_is_fifth_order() {
        let mut errs = vec![];
        for n in [100.0, 200.0, 400.0] {
            let c = StepControl { fixed: Some(1.0 / n), h_max: 1.0, ..Default::default() };
            errs.push(run_osc(c, 1.0).0);
        }
        let p1 = (errs[0] / errs[1]).log2();
        let p2 = (errs[1] / errs[2]).log2();
        assert!(p1 > 4.7 && p1 < 5.3, "order {p1}");
        assert!(p2 > 4.7 && p2 < 5.3, "order {p2}");
    }

    #[test]
    fn dense_output_is_accurate_inside_steps() {
        let w = 2.0 * std::f64::consts::PI;
        let sys = Osc { w };
        let c = StepControl { rtol: 1e-10, atol: 1e-12, h_max: 1.0, ..Default::default() };
        let mut it = Integrator::new(0.0, Vector2::new(1.0, 0.0), (), c);
        let mut worst = 0.0f64;
        it.advance(&sys, 3.0, |d, a, b, _| {
            for k in 1..10 {
                let t = a + (b - a) * k as f64 / 10.0;
                worst = worst.max((d.eval(t)[0] - (w * t).cos()).abs());
            }
        })
        .unwrap();
        assert!(worst < 1e-7, "dense error {worst}");
    }

    #[test]
    fn adaptive_error_follows_tolerance() {
        let (e1, s1, _) = run_osc(StepControl { rtol: 1e-6, atol: 1e-9, h_max: 1.0, ..Default::default() }, 10.0);
        let (e2, s2, _) = run_osc(StepControl { rtol: 1e-9, atol: 1e-12, h_max: 1.0, ..Default::default() }, 10.0);
        assert!(e2 < e1 / 100.0, "{e1} {e2}");
        // Steps grow like tol^(-1/5): 1000× tighter → about 4× more steps.
        let ratio = s2.accepted as f64 / s1.accepted as f64;
        assert!(ratio > 2.5 && ratio < 6.5, "step ratio {ratio}");
    }
}
