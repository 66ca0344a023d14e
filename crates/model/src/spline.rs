//! Periodic cubic splines over several channels sharing one set of knots: the angle
//! interpolation of the time-varying mesh tables (issue: mesh characteristics over one
//! mesh cycle must be exact at the table's nodes and C1 across the wrap of the cycle).
//!
//! Why written here: the spline crates on crates.io (`splines`, `bspline`, `enterpolation`)
//! have no periodic end condition, and none evaluates many channels against one knot
//! search, which is what makes the stepping loop cheap (one interval lookup, then a
//! fixed four-weight sum per channel). The construction is the textbook one (de Boor,
//! *A Practical Guide to Splines*, ch. IV): second derivatives M_i from the cyclic
//! tridiagonal system
//!   h_{i−1}·M_{i−1} + 2(h_{i−1} + h_i)·M_i + h_i·M_{i+1}
//!     = 6·((y_{i+1} − y_i)/h_i − (y_i − y_{i−1})/h_{i−1})   (indices mod n),
//! solved per table in O(n) (cyclic Thomas with a Sherman–Morrison correction), which
//! gives a C2 curve.
//! Blending two splines on the same knots with weights (1 − w, w) is again the spline of
//! the blended data (the construction is linear in y), which is how torque
//! interpolation stays exact and allocation-free.

/// C channels × knots of a periodic cubic spline (fixed-size rows so that evaluation
/// compiles to straight-line arithmetic without bounds checks).
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSpline<const C: usize> {
    /// Node values per knot.
    y: Vec<[f64; C]>,
    /// Second derivatives at the nodes.
    m: Vec<[f64; C]>,
}

/// Knots of a periodic grid: strictly increasing, spanning less than one period.
#[derive(Debug, Clone, PartialEq)]
pub struct Knots {
    x: Vec<f64>,
    period: f64,
    inv_period: f64,
    /// Some(1/h) when the knots are uniform (to 1e-12 of h): direct interval index.
    uniform: Option<f64>,
}

impl Knots {
    /// `x` strictly increasing with `x[n−1] − x[0] < period`; at least 4 knots (checked by
    /// the importer; a violation here is a programming error and returns None).
    pub fn new(x: Vec<f64>, period: f64) -> Option<Knots> {
        let n = x.len();
        let increasing = x.windows(2).all(|w| w[1] > w[0]);
        if n < 4 || !(period > 0.0 && period.is_finite() && increasing && x[n - 1] - x[0] < period) {
            return None;
        }
        let h = period / n as f64;
        let uniform =
            x.iter().enumerate().all(|(i, &xi)| (xi - x[0] - i as f64 * h).abs() <= 1e-12 * h).then_some(1.0 / h);
        Some(Knots { x, period, inv_period: 1.0 / period, uniform })
    }

    /// Number of knots.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// True without knots (never, for knots built by [`Knots::new`]).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// The period, in the knots' unit (rad of pinion roll for the mesh tables).
    pub(crate) fn period(&self) -> f64 {
        self.period
    }
    /// The knot positions, increasing.
    pub(crate) fn nodes(&self) -> &[f64] {
        &self.x
    }

    /// Width of interval i (the last wraps to the first knot plus a period).
    #[inline]
    fn h(&self, i: usize) -> f64 {
        let n = self.x.len();
        if i + 1 < n {
            self.x[i + 1] - self.x[i]
        } else {
            self.x[0] + self.period - self.x[n - 1]
        }
    }

    /// (interval, local coordinate t ∈ [0, 1), width) of abscissa `x` (any real: wrapped).
    #[inline]
    pub fn locate(&self, x: f64) -> (usize, f64, f64) {
        let n = self.x.len();
        let d = x - self.x[0];
        let mut u = d - (d * self.inv_period).floor() * self.period;
        if !(0.0..self.period).contains(&u) {
            u = u.rem_euclid(self.period);
            if u >= self.period {
                u = 0.0;
            }
        }
        let i = match self.uniform {
            Some(inv_h) => ((u * inv_h) as usize).min(n - 1),
            None => {
                let xa = self.x[0] + u;
                self.x.partition_point(|&k| k <= xa).saturating_sub(1)
            }
        };
        let h = self.h(i);
        let t = ((self.x[0] + u - self.x[i]) / h).clamp(0.0, 1.0);
        (i, t, h)
    }
}

/// Solves the cyclic tridiagonal system sub_i·x_{i−1} + diag_i·x_i + sup_i·x_{i+1} = r_i
/// (indices mod n, n ≥ 3) for C right-hand sides in O(n·C): Thomas' algorithm with the
/// Sherman–Morrison correction for the two corner entries (Press et al., *Numerical
/// Recipes*, §2.7). The spline's matrix is strictly diagonally dominant, so no pivoting.
fn cyclic_solve<const C: usize>(sub: &[f64], diag: &[f64], sup: &[f64], r: Vec<[f64; C]>) -> Vec<[f64; C]> {
    let n = diag.len();
    let (alpha, beta) = (sup[n - 1], sub[0]); // corners: row n−1 → x_0, row 0 → x_{n−1}
    let gamma = -diag[0];
    let mut b = diag.to_vec();
    b[0] -= gamma;
    b[n - 1] -= alpha * beta / gamma;
    // Thomas on the tridiagonal part for r and for u = (γ, 0, …, 0, α).
    let mut cp = vec![0.0; n];
    let mut x = r;
    let mut z = vec![0.0; n];
    z[0] = gamma;
    z[n - 1] = alpha;
    let mut piv = b[0];
    cp[0] = sup[0] / piv;
    x[0].iter_mut().for_each(|v| *v /= piv);
    z[0] /= piv;
    for i in 1..n {
        piv = b[i] - sub[i] * cp[i - 1];
        cp[i] = if i + 1 < n { sup[i] / piv } else { 0.0 };
        let prev = x[i - 1];
        for (v, p) in x[i].iter_mut().zip(prev) {
            *v = (*v - sub[i] * p) / piv;
        }
        z[i] = (z[i] - sub[i] * z[i - 1]) / piv;
    }
    for i in (0..n - 1).rev() {
        let next = x[i + 1];
        for (v, q) in x[i].iter_mut().zip(next) {
            *v -= cp[i] * q;
        }
        z[i] -= cp[i] * z[i + 1];
    }
    let denom = 1.0 + z[0] + beta * z[n - 1] / gamma;
    let (x0, xl) = (x[0], x[n - 1]);
    for (xi, zi) in x.iter_mut().zip(&z) {
        for c in 0..C {
            xi[c] -= zi * (x0[c] + beta * xl[c] / gamma) / denom;
        }
    }
    x
}

/// Value and first derivative (per unit of the abscissa) of one channel.
pub type ValueSlope = (f64, f64);

impl<const C: usize> PeriodicSpline<C> {
    /// The interpolating periodic spline of `values` (one row of C channels per knot).
    pub fn new(knots: &Knots, values: Vec<[f64; C]>) -> PeriodicSpline<C> {
        let n = knots.len();
        assert_eq!(values.len(), n, "spline data size");
        // Row i: h_{i−1}·M_{i−1} + 2(h_{i−1} + h_i)·M_i + h_i·M_{i+1} = r_i, cyclic.
        let sub: Vec<f64> = (0..n).map(|i| knots.h((i + n - 1) % n)).collect();
        let sup: Vec<f64> = (0..n).map(|i| knots.h(i)).collect();
        let diag: Vec<f64> = (0..n).map(|i| 2.0 * (sub[i] + sup[i])).collect();
        let rhs: Vec<[f64; C]> = (0..n)
            .map(|i| {
                let (ip, inx) = ((i + n - 1) % n, (i + 1) % n);
                std::array::from_fn(|c| {
                    6.0 * ((values[inx][c] - values[i][c]) / sup[i] - (values[i][c] - values[ip][c]) / sub[i])
                })
            })
            .collect();
        let m = cyclic_solve(&sub, &diag, &sup, rhs);
        PeriodicSpline { y: values, m }
    }

    /// Node value of channel c at knot i.
    pub fn node(&self, i: usize, c: usize) -> f64 {
        self.y[i][c]
    }

    /// All channels at knot i.
    pub fn row(&self, i: usize) -> &[f64; C] {
        &self.y[i]
    }

    /// Overwrite self with (1 − w)·a + w·b (same knots). No allocation.
    pub fn blend_from(&mut self, a: &PeriodicSpline<C>, b: &PeriodicSpline<C>, w: f64) {
        for (dst, src) in [(&mut self.y, (&a.y, &b.y)), (&mut self.m, (&a.m, &b.m))] {
            for (o, (p, q)) in dst.iter_mut().zip(src.0.iter().zip(src.1)) {
                for c in 0..C {
                    o[c] = p[c] + w * (q[c] - p[c]);
                }
            }
        }
    }

    /// The first N ≤ C channels at located position `loc` (from [`Knots::locate`]) as
    /// (value, slope per unit of the abscissa).
    #[inline]
    pub fn eval<const N: usize>(&self, loc: (usize, f64, f64)) -> [ValueSlope; N] {
        let (i, t, h) = loc;
        let j = if i + 1 < self.y.len() { i + 1 } else { 0 };
        let s = 1.0 - t;
        let h6 = h * h / 6.0;
        let inv_h = 1.0 / h;
        let (wa, wb) = (h6 * (s * s * s - s), h6 * (t * t * t - t));
        let (da, db) = (-(3.0 * s * s - 1.0) * h / 6.0, (3.0 * t * t - 1.0) * h / 6.0);
        let (yi, yj, mi, mj) = (&self.y[i], &self.y[j], &self.m[i], &self.m[j]);
        std::array::from_fn(|c| {
            let (y0, y1, m0, m1) = (yi[c], yj[c], mi[c], mj[c]);
            (s * y0 + t * y1 + wa * m0 + wb * m1, (y1 - y0) * inv_h + da * m0 + db * m1)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn grid(n: usize, jitter: f64) -> Knots {
        let x =
            (0..n).map(|i| 0.3 + TAU * (i as f64 + jitter * ((i * 7 % 5) as f64 - 2.0) / 10.0) / n as f64).collect();
        Knots::new(x, TAU).unwrap()
    }

    fn eval<const C: usize>(s: &PeriodicSpline<C>, k: &Knots, x: f64, c: usize) -> ValueSlope {
        s.eval::<C>(k.locate(x))[c]
    }

    #[test]
    fn exact_at_nodes_and_c1_across_the_wrap() {
        for jitter in [0.0, 1.0] {
            let k = grid(64, jitter);
            let f = |x: f64| (x.sin() + 0.3 * (3.0 * x).cos(), 1e-6 * (2.0 * x).sin() + 5.0);
            let vals: Vec<[f64; 2]> = k.nodes().iter().map(|&x| [f(x).0, f(x).1]).collect();
            let s = PeriodicSpline::new(&k, vals);
            for (i, &x) in k.nodes().iter().enumerate() {
                assert_eq!(eval(&s, &k, x, 0).0, s.node(i, 0));
                assert!((eval(&s, &k, x, 1).0 - f(x).1).abs() <= 1e-15 * 5.0);
                // The same node one period later.
                assert!((eval(&s, &k, x + TAU, 0).0 - f(x).0).abs() < 1e-13);
            }
            // Value and slope continuous across the wrap (last interval → first knot).
            let x0 = k.nodes()[0];
            for c in 0..2 {
                let (l, r) = (eval(&s, &k, x0 - 1e-11, c), eval(&s, &k, x0 + 1e-11, c));
                let scale = if c == 0 { 1.0 } else { 1e-6 };
                assert!((l.0 - r.0).abs() < 1e-9 * scale, "value jump {l:?} {r:?}");
                assert!((l.1 - r.1).abs() < 1e-7 * scale, "slope jump {l:?} {r:?}");
            }
            // Accuracy and slope between nodes.
            for q in 0..200 {
                let x = 0.01 + q as f64 * 0.0317;
                let (v, d) = eval(&s, &k, x, 0);
                assert!((v - f(x).0).abs() < 1e-4, "{x}: {v} vs {}", f(x).0);
                assert!((d - (x.cos() - 0.9 * (3.0 * x).sin())).abs() < 2e-3);
            }
        }
    }

    #[test]
    fn constant_data_is_reproduced_and_blend_is_the_spline_of_the_blend() {
        let k = grid(16, 1.0);
        let s = PeriodicSpline::new(&k, vec![[0.123456789]; 16]);
        for q in 0..100 {
            let (v, d) = eval(&s, &k, q as f64 * 0.1, 0);
            assert!((v - 0.123456789).abs() < 1e-16 && d.abs() < 1e-14);
        }
        let a = PeriodicSpline::new(&k, (0..16).map(|i| [(i as f64).sin()]).collect());
        let b = PeriodicSpline::new(&k, (0..16).map(|i| [(i as f64 * 0.5).cos()]).collect());
        let mut mix = a.clone();
        mix.blend_from(&a, &b, 0.3);
        let direct =
            PeriodicSpline::new(&k, (0..16).map(|i| [0.7 * (i as f64).sin() + 0.3 * (i as f64 * 0.5).cos()]).collect());
        for q in 0..100 {
            let x = q as f64 * 0.07;
            assert!((eval(&mix, &k, x, 0).0 - eval(&direct, &k, x, 0).0).abs() < 1e-13);
        }
    }

    #[test]
    fn cyclic_solver_matches_a_dense_solve_and_scales() {
        let k = grid(37, 1.0);
        let vals: Vec<[f64; 1]> = k.nodes().iter().map(|x| [(3.0 * x).sin() + 0.1 * x.cos()]).collect();
        let s = PeriodicSpline::new(&k, vals.clone());
        let n = k.len();
        let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
        let mut r = nalgebra::DVector::<f64>::zeros(n);
        for i in 0..n {
            let (ip, inx) = ((i + n - 1) % n, (i + 1) % n);
            let (hp, hi) = (k.h(ip), k.h(i));
            a[(i, ip)] += hp;
            a[(i, i)] += 2.0 * (hp + hi);
            a[(i, inx)] += hi;
            r[i] = 6.0 * ((vals[inx][0] - vals[i][0]) / hi - (vals[i][0] - vals[ip][0]) / hp);
        }
        let m = a.lu().solve(&r).expect("dense solve");
        for i in 0..n {
            assert!((s.m[i][0] - m[i]).abs() < 1e-9 * m.amax(), "{i}: {} vs {}", s.m[i][0], m[i]);
        }
        // A large table builds quickly (O(n)): 20 000 knots.
        let big = Knots::new((0..20_000).map(|i| i as f64 * TAU / 20_000.0).collect(), TAU).unwrap();
        let t0 = std::time::Instant::now();
        let b = PeriodicSpline::new(&big, big.nodes().iter().map(|x| [x.sin()]).collect());
        assert!((b.eval::<1>(big.locate(1.0))[0].0 - 1f64.sin()).abs() < 1e-12);
        println!("20 000 knots: {:?}", t0.elapsed());
    }

    #[test]
    fn bad_knots_are_refused() {
        assert!(Knots::new(vec![0.0, 1.0, 1.0, 2.0], TAU).is_none());
        assert!(Knots::new(vec![0.0, 1.0, 2.0, 7.0], TAU).is_none());
        assert!(Knots::new(vec![0.0, 1.0, 2.0], TAU).is_none());
    }
}
