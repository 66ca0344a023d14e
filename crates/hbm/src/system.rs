//! A mechanical system whose nonlinearity acts through a few scalar coordinates, and its
//! harmonic balance residual condensed onto them.
//!
//! The system (n coordinates q, m nonlinear channels):
//!   q̈ = A·q + B·q̇ + e(τ) + Bf·φ(τ),
//!   φ_j = f_j(u, u̇) − kref_j·z_j − cref_j·ż_j,   z = W·q,
//!   u_j = z_j + r_j(τ),   u̇_j = ż_j + Ω·r_j′(τ),   τ = Ωt,
//! where A and B already hold the reference linear element kref/cref (so that A is
//! regular even when the nonlinear element alone leaves a coordinate free, as the
//! separated gear mesh leaves a2), e is the external excitation and r a prescribed
//! offset (the gear's loaded transmission error, a gap). For the gear model these are
//! the equations of motion (8a)–(8d) of Cheng & Lim (2003) reduced as in §4.1, with the
//! mesh force law (9)–(10): see [`super::gear`].
//!
//! Harmonic balance writes q, e, φ as Fourier series of H harmonics (see [`super::aft`])
//! and asks each harmonic to balance:
//!   S_k(Ω)·Q_k = E_k + Bf·Φ_k,   S_k = −(kΩ)²·I − ikΩ·B − A.
//! The unknowns of the full problem are the n(2H+1) coefficients Q. Because the
//! nonlinear force depends on q only through z = W·q, the linear part is eliminated
//! exactly per harmonic (a Schur complement, not an approximation):
//!   Z_k = W·S_k⁻¹·E_k + (W·S_k⁻¹·Bf)·Φ_k(Z),
//! m(2H+1) unknowns instead of n(2H+1); Q is recovered from Z afterwards by the first
//! equation, and [`Hb::full_residual`] checks the full n-coordinate balance of a solution
//! (tested). Φ(Z) comes by AFT: Z → samples of u, u̇ → f → FFT; its Jacobian is the
//! Galerkin matrix of ∂f/∂u, ∂f/∂u̇ sampled ([`super::aft::Aft::add_product_matrix`]).
//!
//! **Sub-harmonic (period-k) solutions** ([`Hb::with_period_multiple`]): the same balance
//! written in the base frequency Ω/k, i.e. over k excitation periods (Krack & Gross 2019,
//! §2.4, where the base frequency of a sub-harmonic response is Ω/ν). Harmonic j of the
//! base has frequency jΩ/k; the excitation E and the offset r, periodic in the excitation
//! period, occupy the harmonics j = k·i only (E_j = E_{j/k}, else 0), and a law read at
//! an instant gets the excitation phase kτ_b (τ_b = Ωt/k the base phase). Ω stays the
//! excitation frequency in every interface (`receptance(Ω)`, [`At::omega`]); only the
//! harmonic frequencies and the rates ż = (Ω/k)·dz/dτ_b use the base. For k = 1 every
//! expression is the one above.

use nalgebra::{Complex, DMatrix, DVector};

use super::aft::{self, Aft};

/// Where in the period a law is evaluated: sample `n` of `samples` (τ = 2πn/samples)
/// at the frequency Ω (rad/s of τ). A time-invariant law ignores it; a time-varying one
/// (the NLTV mesh, [`super::nltv`]) reads its coefficients at τ and its rate terms
/// scale with Ω.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At {
    /// Sample index n.
    pub n: usize,
    /// Samples per period.
    pub samples: usize,
    /// Phase τ = 2πn/samples, rad.
    pub tau: f64,
    /// Frequency Ω of τ = Ωt, rad/s.
    pub omega: f64,
}

impl At {
    /// The time between samples of a period-one balance, 2π/(samples·Ω), s (a period-k
    /// balance's samples are k times as far apart; only the contact layer of continuation
    /// in torque uses this, `layer::layer_fraction`, and only with k = 1).
    pub fn interval(&self) -> f64 {
        std::f64::consts::TAU / (self.samples as f64 * self.omega)
    }
}

/// The nonlinear element: forces f (m) and their derivatives ∂f/∂u, ∂f/∂u̇ (m×m,
/// row-major) at one instant, from the channel coordinates u and rates u̇ (SI).
pub trait NonlinearLaw: Send + Sync {
    /// Forces `f` (m) and their derivatives `dfdu`, `dfdud` (m×m, row-major) at `at`
    /// from `u` and `ud` (m each).
    fn eval(&self, at: At, u: &[f64], ud: &[f64], f: &mut [f64], dfdu: &mut [f64], dfdud: &mut [f64]);

    /// The forces alone, for a residual without its Jacobian; `dfdu`, `dfdud` are
    /// scratch (m×m) that the default passes to [`NonlinearLaw::eval`]. A law whose
    /// derivatives cost much more than its forces (the NLTV mesh: two 9×9 matrices a
    /// sample) skips them.
    fn force(&self, at: At, u: &[f64], ud: &[f64], f: &mut [f64], dfdu: &mut [f64], dfdud: &mut [f64]) {
        self.eval(at, u, ud, f, dfdu, dfdud);
    }
}

/// The system of the module doc.
pub struct LocalSystem {
    /// A (n×n), 1/s² (in the units of each coordinate).
    pub a: DMatrix<f64>,
    /// B (n×n), 1/s.
    pub b: DMatrix<f64>,
    /// E_k, k = 0, 1, …: complex amplitudes of e (X_k = c_k − i·s_k); beyond the last, 0.
    pub forcing: Vec<DVector<Complex<f64>>>,
    /// W (m×n): z = W·q.
    pub w: DMatrix<f64>,
    /// Bf (n×m): where each channel's force acts.
    pub bf: DMatrix<f64>,
    /// kref per channel (already in A), the reference stiffness.
    pub(crate) kref: Vec<f64>,
    /// cref per channel (already in B), the reference damping.
    pub(crate) cref: Vec<f64>,
    /// r_j(τ) per channel as real Fourier coefficients of its own length (odd).
    pub offset: Vec<Vec<f64>>,
    /// The nonlinear element f(u, u̇).
    pub(crate) law: Box<dyn NonlinearLaw>,
    /// Typical magnitude of z (for scaling tolerances and arc length), per channel.
    pub z_scale: f64,
}

impl std::fmt::Debug for LocalSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LocalSystem {{ n: {}, m: {} }}", self.n(), self.m())
    }
}

impl LocalSystem {
    /// Coordinates n.
    pub(crate) fn n(&self) -> usize {
        self.a.nrows()
    }
    /// Nonlinear channels m.
    pub(crate) fn m(&self) -> usize {
        self.w.nrows()
    }
}

/// Why a harmonic balance evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HbError {
    /// S_k(Ω) cannot be inverted (a resonance of the linear part).
    #[error("the linear part is singular at harmonic {harmonic} of Ω = {omega} rad/s")]
    SingularLinear {
        /// Harmonic k.
        harmonic: usize,
        /// Ω, rad/s.
        omega: f64,
    },
    /// The Jacobian of the condensed balance cannot be inverted.
    #[error("the harmonic balance Jacobian is singular at Ω = {omega} rad/s")]
    SingularJacobian {
        /// Ω, rad/s.
        omega: f64,
    },
    /// Newton (or the corrector) did not reach the tolerance.
    #[error(
        "Newton did not converge at Ω = {omega} rad/s: residual {residual:e} (relative) after {iterations} iterations"
    )]
    NoConvergence {
        /// Ω, rad/s.
        omega: f64,
        /// Last residual, relative to the scale of Z.
        residual: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// The residual is NaN or infinite.
    #[error("non-finite residual at Ω = {omega} rad/s")]
    NonFinite {
        /// Ω, rad/s.
        omega: f64,
    },
    /// The continuation found no next point at any step size.
    #[error("continuation stopped at Ω = {omega} rad/s: step below the minimum ({reason})")]
    StepTooSmall {
        /// The parameter where it stopped (Ω, rad/s, for a frequency branch).
        omega: f64,
        /// The last corrector's error.
        reason: String,
    },
    /// Inputs that do not make a problem; the text says why.
    #[error("{0}")]
    Setup(String),
}

/// The condensed linear part at one Ω, per harmonic k = 0..=H.
#[derive(Debug, Clone)]
pub struct Receptance {
    /// Ω it was computed at, rad/s.
    pub(crate) omega: f64,
    /// W·S_k⁻¹·Bf (m×m).
    pub r: Vec<DMatrix<Complex<f64>>>,
    /// W·S_k⁻¹·E_k (m).
    pub p: Vec<DVector<Complex<f64>>>,
    /// S_k⁻¹·Bf (n×m): to recover Q.
    pub(crate) hb: Vec<DMatrix<Complex<f64>>>,
    /// S_k⁻¹·E_k (n): to recover Q.
    pub(crate) he: Vec<DVector<Complex<f64>>>,
}

/// The discretised problem: H harmonics, N samples.
#[derive(Debug)]
pub struct Hb<'a> {
    /// The system balanced.
    pub(crate) sys: &'a LocalSystem,
    /// The AFT transforms.
    pub aft: Aft,
    /// k: the balance spans k excitation periods, in harmonics of Ω/k (module doc).
    multiple: usize,
    /// r_j(τ_n) and r_j′(τ_n) (per unit τ), channel-major.
    r: Vec<f64>,
    rd: Vec<f64>,
}

/// Residual (and optionally Jacobian) of the condensed balance.
pub struct Eval {
    /// The residual (of the condensed balance: Z − (R·Φ(Z) + P), channel-major).
    pub residual: DVector<f64>,
    /// Its Jacobian ∂R/∂Z, when asked for.
    pub jacobian: Option<DMatrix<f64>>,
}

impl<'a> Hb<'a> {
    /// The period-one balance of `sys` with `harmonics` harmonics on `samples` samples.
    pub fn new(sys: &'a LocalSystem, harmonics: usize, samples: usize) -> Result<Hb<'a>, HbError> {
        Self::with_period_multiple(sys, harmonics, samples, 1)
    }

    /// The balance over `multiple` = k excitation periods, in `harmonics` harmonics of
    /// Ω/k on `samples` samples of the k periods (module doc). `samples` must be a
    /// multiple of k, so that every sample's excitation phase kτ_b is one of the
    /// samples' phases (a law tabulated per sample, as the NLTV mesh is, reads it there).
    pub fn with_period_multiple(
        sys: &'a LocalSystem,
        harmonics: usize,
        samples: usize,
        multiple: usize,
    ) -> Result<Hb<'a>, HbError> {
        if multiple == 0 || !samples.is_multiple_of(multiple) {
            return Err(HbError::Setup(format!(
                "period multiple {multiple}: must be ≥ 1 and divide the {samples} samples"
            )));
        }
        if samples <= 2 * harmonics {
            return Err(HbError::Setup(format!(
                "{samples} samples per period cannot hold {harmonics} harmonics (need > 2H)"
            )));
        }
        let aft = Aft::new(harmonics, samples);
        let (m, nn) = (sys.m(), samples);
        let kf = multiple as f64;
        let mut r = vec![0.0; m * nn];
        let mut rd = vec![0.0; m * nn];
        for j in 0..m {
            let c = &sys.offset[j];
            let kmax = (c.len().saturating_sub(1)) / 2;
            for i in 0..nn {
                let t = aft.tau(i);
                let mut v = c.first().copied().unwrap_or(0.0);
                let mut d = 0.0;
                // Harmonic k of the excitation is harmonic k·multiple of the base; d is
                // dr/dτ_b.
                for k in 1..=kmax {
                    let kb = k as f64 * kf;
                    let (s, co) = (kb * t).sin_cos();
                    let (a, b) = (c[2 * k - 1], c[2 * k]);
                    v += a * co + b * s;
                    d += kb * (b * co - a * s);
                }
                r[j * nn + i] = v;
                rd[j * nn + i] = d;
            }
        }
        Ok(Hb { sys, aft, multiple, r, rd })
    }

    /// k of [`Hb::with_period_multiple`] (1: the excitation period).
    pub fn period_multiple(&self) -> usize {
        self.multiple
    }

    /// The base frequency Ω/k of the harmonics at excitation frequency Ω.
    pub fn base_omega(&self, omega: f64) -> f64 {
        omega / self.multiple as f64
    }

    /// Coefficients per channel, 2H + 1.
    pub fn l(&self) -> usize {
        self.aft.len()
    }

    /// Unknowns m(2H + 1).
    pub fn dim(&self) -> usize {
        self.sys.m() * self.l()
    }

    /// The condensed linear part at Ω (rad/s of τ).
    pub fn receptance(&self, omega: f64) -> Result<Receptance, HbError> {
        let s = self.sys;
        let n = s.n();
        let h = self.aft.harmonics;
        let a = s.a.map(|v| Complex::new(v, 0.0));
        let b = s.b.map(|v| Complex::new(v, 0.0));
        let wc = s.w.map(|v| Complex::new(v, 0.0));
        let bfc = s.bf.map(|v| Complex::new(v, 0.0));
        let zero = DVector::<Complex<f64>>::zeros(n);
        let w_identity = s.w.nrows() == n && s.w == DMatrix::<f64>::identity(n, n);
        let mut out = Receptance { omega, r: vec![], p: vec![], hb: vec![], he: vec![] };
        let wb = self.base_omega(omega);
        for k in 0..=h {
            let kw = k as f64 * wb;
            let sk =
                DMatrix::<Complex<f64>>::identity(n, n) * Complex::new(-kw * kw, 0.0) - &b * Complex::new(0.0, kw) - &a;
            let lu = sk.lu();
            let e = if k % self.multiple == 0 { s.forcing.get(k / self.multiple).unwrap_or(&zero) } else { &zero };
            let (Some(hb), Some(he)) = (lu.solve(&bfc), lu.solve(e)) else {
                return Err(HbError::SingularLinear { harmonic: k, omega });
            };
            // W = I (the NLTV system balances all coordinates): W·X is X, and the 9×9
            // complex products would cost more than the LU.
            if w_identity {
                out.r.push(hb.clone());
                out.p.push(he.clone());
            } else {
                out.r.push(&wc * &hb);
                out.p.push(&wc * &he);
            }
            out.hb.push(hb);
            out.he.push(he);
        }
        Ok(out)
    }

    /// Samples of z_j, dz_j/dτ for all channels (channel-major, N each).
    fn channel_samples(&mut self, z: &DVector<f64>) -> (Vec<f64>, Vec<f64>) {
        let (m, l, nn) = (self.sys.m(), self.l(), self.aft.samples);
        let mut zs = vec![0.0; m * nn];
        let mut dzs = vec![0.0; m * nn];
        let mut dc = vec![0.0; l];
        for j in 0..m {
            let c = &z.as_slice()[j * l..(j + 1) * l];
            self.aft.synthesize(c, &mut zs[j * nn..(j + 1) * nn]);
            aft::derivative(c, &mut dc);
            self.aft.synthesize(&dc, &mut dzs[j * nn..(j + 1) * nn]);
        }
        (zs, dzs)
    }

    /// Channel coordinates u, u̇ (SI) and forces f with their derivatives at every sample
    /// (channel-major; derivatives `[n][j][l]`).
    pub fn forces(&mut self, z: &DVector<f64>, omega: f64) -> ChannelSamples {
        self.samples(z, omega, true)
    }

    /// [`Hb::forces`]; without `jacobian` the derivatives are left empty (not computed).
    fn samples(&mut self, z: &DVector<f64>, omega: f64, jacobian: bool) -> ChannelSamples {
        let (m, nn) = (self.sys.m(), self.aft.samples);
        let nd = if jacobian { nn * m * m } else { 0 };
        let (zs, dzs) = self.channel_samples(z);
        let wb = self.base_omega(omega);
        let mut s = ChannelSamples {
            u: vec![0.0; m * nn],
            ud: vec![0.0; m * nn],
            z: zs,
            zd: dzs.iter().map(|v| v * wb).collect(),
            f: vec![0.0; m * nn],
            dfdu: vec![0.0; nd],
            dfdud: vec![0.0; nd],
        };
        let (mut u, mut ud, mut f) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let (mut du, mut dud) = (vec![0.0; m * m], vec![0.0; m * m]);
        for i in 0..nn {
            for j in 0..m {
                u[j] = s.z[j * nn + i] + self.r[j * nn + i];
                ud[j] = s.zd[j * nn + i] + wb * self.rd[j * nn + i];
                s.u[j * nn + i] = u[j];
                s.ud[j * nn + i] = ud[j];
            }
            // The excitation phase of sample i (for k = 1, sample i itself).
            let ne = (self.multiple * i) % nn;
            let at = At { n: ne, samples: nn, tau: self.aft.tau(ne), omega };
            if jacobian {
                self.sys.law.eval(at, &u, &ud, &mut f, &mut du, &mut dud);
                s.dfdu[i * m * m..(i + 1) * m * m].copy_from_slice(&du);
                s.dfdud[i * m * m..(i + 1) * m * m].copy_from_slice(&dud);
            } else {
                self.sys.law.force(at, &u, &ud, &mut f, &mut du, &mut dud);
            }
            for j in 0..m {
                s.f[j * nn + i] = f[j];
            }
        }
        s
    }

    /// Fourier coefficients Φ of φ = f − kref·z − cref·ż, channel-major (m·L).
    fn phi(&mut self, s: &ChannelSamples) -> DVector<f64> {
        let (m, l, nn) = (self.sys.m(), self.l(), self.aft.samples);
        let mut out = DVector::zeros(m * l);
        let mut buf = vec![0.0; nn];
        for j in 0..m {
            let (kr, cr) = (self.sys.kref[j], self.sys.cref[j]);
            for i in 0..nn {
                buf[i] = s.f[j * nn + i] - kr * s.z[j * nn + i] - cr * s.zd[j * nn + i];
            }
            self.aft.analyze(&buf, &mut out.as_mut_slice()[j * l..(j + 1) * l]);
        }
        out
    }

    /// y = R·Φ + P in the real layout (channel-major), per harmonic.
    fn apply_receptance(&self, rec: &Receptance, phi: &DVector<f64>) -> DVector<f64> {
        let (m, l, h) = (self.sys.m(), self.l(), self.aft.harmonics);
        let mut y = DVector::zeros(m * l);
        for j in 0..m {
            y[j * l] = rec.p[0][j].re;
            for k in 1..=h {
                y[j * l + 2 * k - 1] = rec.p[k][j].re;
                y[j * l + 2 * k] = -rec.p[k][j].im;
            }
            for c in 0..m {
                y[j * l] += rec.r[0][(j, c)].re * phi[c * l];
                for k in 1..=h {
                    let r = rec.r[k][(j, c)];
                    let (pc, ps) = (phi[c * l + 2 * k - 1], phi[c * l + 2 * k]);
                    y[j * l + 2 * k - 1] += r.re * pc + r.im * ps;
                    y[j * l + 2 * k] += r.re * ps - r.im * pc;
                }
            }
        }
        y
    }

    /// Residual Z − (R·Φ(Z) + P) and, if asked, its Jacobian in Z.
    pub fn eval(&mut self, z: &DVector<f64>, rec: &Receptance, jacobian: bool) -> Eval {
        let omega = rec.omega;
        let wb = self.base_omega(omega);
        let s = self.samples(z, omega, jacobian);
        let phi = self.phi(&s);
        let residual = z - self.apply_receptance(rec, &phi);
        if !jacobian {
            return Eval { residual, jacobian: None };
        }
        let (m, l, nn, h) = (self.sys.m(), self.l(), self.aft.samples, self.aft.harmonics);
        let dim = m * l;
        // dΦ/dZ, block (j, c) = T(∂f_j/∂u_c) + Ω_b·T(∂f_j/∂u̇_c)·D − δ_jc(kref + cref·Ω_b·D),
        // Ω_b = Ω/k the base frequency.
        let mut dphi = DMatrix::<f64>::zeros(dim, dim);
        let mut g = vec![0.0; nn];
        let mut blk = vec![0.0; l * l];
        let mut blk_d = vec![0.0; l * l];
        for j in 0..m {
            for c in 0..m {
                blk.iter_mut().for_each(|v| *v = 0.0);
                blk_d.iter_mut().for_each(|v| *v = 0.0);
                let idx = j * m + c;
                for (i, gi) in g.iter_mut().enumerate() {
                    *gi = s.dfdu[i * m * m + idx];
                }
                if g.iter().any(|v| *v != 0.0) {
                    self.aft.add_product_matrix(&g, 1.0, &mut blk);
                }
                for (i, gi) in g.iter_mut().enumerate() {
                    *gi = s.dfdud[i * m * m + idx];
                }
                if g.iter().any(|v| *v != 0.0) {
                    self.aft.add_product_matrix(&g, wb, &mut blk_d);
                }
                if j == c {
                    let (kr, cr) = (self.sys.kref[j], self.sys.cref[j]);
                    for q in 0..l {
                        blk[q * l + q] -= kr;
                        blk_d[q * l + q] -= cr * wb;
                    }
                }
                aft::times_derivative(&mut blk_d, l);
                for q in 0..l {
                    for p in 0..l {
                        dphi[(j * l + q, c * l + p)] = blk[q * l + p] + blk_d[q * l + p];
                    }
                }
            }
        }
        // J = I − R·dΦ/dZ, R acting per harmonic as [[Rr, Ri], [−Ri, Rr]] on (c_k, s_k).
        let mut jac = DMatrix::<f64>::identity(dim, dim);
        for j in 0..m {
            for c in 0..m {
                let r0 = rec.r[0][(j, c)].re;
                for col in 0..dim {
                    jac[(j * l, col)] -= r0 * dphi[(c * l, col)];
                }
                for k in 1..=h {
                    let r = rec.r[k][(j, c)];
                    let (rc, rs) = (c * l + 2 * k - 1, c * l + 2 * k);
                    let (oc, os) = (j * l + 2 * k - 1, j * l + 2 * k);
                    for col in 0..dim {
                        let (pc, ps) = (dphi[(rc, col)], dphi[(rs, col)]);
                        jac[(oc, col)] -= r.re * pc + r.im * ps;
                        jac[(os, col)] -= r.re * ps - r.im * pc;
                    }
                }
            }
        }
        Eval { residual, jacobian: Some(jac) }
    }

    /// Fourier coefficients of all n coordinates (n × L, row i = coordinate i) of a
    /// solution Z: Q_k = S_k⁻¹(E_k + Bf·Φ_k).
    pub fn coordinates(&mut self, z: &DVector<f64>, rec: &Receptance) -> DMatrix<f64> {
        let s = self.samples(z, rec.omega, false);
        let phi = self.phi(&s);
        let (n, m, l, h) = (self.sys.n(), self.sys.m(), self.l(), self.aft.harmonics);
        let mut q = DMatrix::zeros(n, l);
        for k in 0..=h {
            let phik = DVector::<Complex<f64>>::from_fn(m, |c, _| {
                if k == 0 {
                    Complex::new(phi[c * l], 0.0)
                } else {
                    Complex::new(phi[c * l + 2 * k - 1], -phi[c * l + 2 * k])
                }
            });
            let qk = &rec.he[k] + &rec.hb[k] * phik;
            for i in 0..n {
                if k == 0 {
                    q[(i, 0)] = qk[i].re;
                } else {
                    q[(i, 2 * k - 1)] = qk[i].re;
                    q[(i, 2 * k)] = -qk[i].im;
                }
            }
        }
        q
    }

    /// The balance of the full n-coordinate system at coefficients Q (n × L): per
    /// harmonic S_k·Q_k − E_k − Bf·Φ_k with Φ from z = W·Q; its largest modulus divided
    /// by the largest of |S_k·Q_k| (0 for an exact solution).
    pub fn full_residual(&mut self, q: &DMatrix<f64>, omega: f64) -> f64 {
        let (n, m, l, h) = (self.sys.n(), self.sys.m(), self.l(), self.aft.harmonics);
        let zq = &self.sys.w * q;
        let z = DVector::from_fn(m * l, |i, _| zq[(i / l, i % l)]);
        let s = self.forces(&z, omega);
        let phi = self.phi(&s);
        let (a, b) = (&self.sys.a, &self.sys.b);
        let (mut worst, mut size) = (0.0f64, 0.0f64);
        let zero = DVector::<Complex<f64>>::zeros(n);
        let wb = self.base_omega(omega);
        for k in 0..=h {
            let kw = k as f64 * wb;
            let qk = DVector::<Complex<f64>>::from_fn(n, |i, _| {
                if k == 0 {
                    Complex::new(q[(i, 0)], 0.0)
                } else {
                    Complex::new(q[(i, 2 * k - 1)], -q[(i, 2 * k)])
                }
            });
            let ac = a.map(|v| Complex::new(v, 0.0));
            let bc = b.map(|v| Complex::new(v, 0.0));
            let sq = qk.map(|v| v * (-kw * kw)) - &bc * &qk * Complex::new(0.0, kw) - &ac * &qk;
            let e =
                if k % self.multiple == 0 { self.sys.forcing.get(k / self.multiple).unwrap_or(&zero) } else { &zero };
            let mut res = &sq - e;
            for c in 0..m {
                let pk = if k == 0 {
                    Complex::new(phi[c * l], 0.0)
                } else {
                    Complex::new(phi[c * l + 2 * k - 1], -phi[c * l + 2 * k])
                };
                for i in 0..n {
                    res[i] -= self.sys.bf[(i, c)] * pk;
                }
            }
            worst = worst.max(res.iter().map(|v| v.norm()).fold(0.0, f64::max));
            size = size.max(sq.iter().map(|v| v.norm()).fold(0.0, f64::max));
        }
        worst / size.max(f64::MIN_POSITIVE)
    }
}

/// Samples of one period at a solution (channel-major, N per channel; derivatives
/// per sample, m×m row-major).
#[derive(Debug, Clone)]
pub struct ChannelSamples {
    /// z = W·q.
    pub(crate) z: Vec<f64>,
    /// ż.
    pub(crate) zd: Vec<f64>,
    /// u = z + r.
    pub(crate) u: Vec<f64>,
    /// u̇.
    pub(crate) ud: Vec<f64>,
    /// Forces f(u, u̇).
    pub f: Vec<f64>,
    /// ∂f/∂u per sample.
    pub dfdu: Vec<f64>,
    /// ∂f/∂u̇ per sample.
    pub(crate) dfdud: Vec<f64>,
}
