//! A TCA run: the base pair's path, the contact over the sampled mesh cycles (the
//! envelope of all pairs), unloaded TE, transitions, edge contact, ellipses, and the
//! mean-point quantities beside the blank-based construction of `physics::geometry`.

use super::blank::Edge;
use super::contact::Contact;
use super::ellipse::{ellipse, second_form, tangent_basis, Ellipse};
use super::machine::V3;
use super::{GearSet, TcaError};
use hypoid_model::geometry::MeanPointMesh;

/// Arcseconds per radian (648000/π).
pub const ARCSEC_PER_RAD: f64 = 206_264.806_247_096_36;

/// A contact with where it lies on the projected gear tooth.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PathPoint {
    /// Pinion roll angle φ₁, rad.
    pub(crate) phi1: f64,
    /// Tooth pair k (0 the base pair).
    pub pair: i32,
    /// Gear angle φ₂ of this pair's contact, rad.
    pub phi2: f64,
    /// φ₂ − φ₁·z₁/z₂, rad.
    pub te: f64,
    /// Axial section (L, ρ) of the contact point on the gear: L along the gear axis, m.
    pub l: f64,
    /// ρ, the distance from the gear axis, m.
    pub rho: f64,
    /// ξ, along the gear root line, m.
    pub xi: f64,
    /// η, the height above the root line, m.
    pub eta: f64,
    /// Pinion blade coordinate s₁ (from the cutter tip), m.
    pub s1: f64,
    /// Gear blade coordinate s₂ (from the cutter tip), m.
    pub s2: f64,
    /// The blank limit the point lies beyond, if any.
    pub(crate) edge: Option<Edge>,
    /// Iterations of the contact solver.
    pub(crate) iterations: usize,
    /// Largest scaled residual of the contact equations.
    pub(crate) residual: f64,
    /// Contact point in the fixed frame, m.
    pub point: [f64; 3],
    /// Unit normal in the fixed frame (the force of the pinion on the gear).
    pub normal: [f64; 3],
}

/// One roll position of the cycle.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CyclePoint {
    /// Pinion roll angle φ₁, rad.
    pub phi1: f64,
    /// Unloaded TE of the gear, rad (the envelope over the pairs inside the blank).
    pub te: Option<f64>,
    /// The envelope's contact (the pair in contact), if any.
    pub contact: Option<PathPoint>,
    /// Its contact ellipse, when asked for.
    pub ellipse: Option<Ellipse>,
    /// Pairs whose flanks have a contact solution inside the blank at this roll.
    pub pairs_inside: usize,
    /// A pair outside the blank would be ahead of the envelope: contact on an edge.
    pub edge_contact: Option<Edge>,
    /// Every pair with a contact solution: (pair k, its TE in rad, the blank limit it
    /// lies beyond).
    pub candidates: Vec<(i32, f64, Option<Edge>)>,
}

/// The mean-point quantities of the TCA beside those of `hypoid_model::geometry`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeanPoint {
    /// Mean point in the fixed frame of `hypoid_model::geometry` (pinion at y > 0), m.
    pub point: [f64; 3],
    /// Unit normal there (the force of the pinion on the gear).
    pub normal: [f64; 3],
    /// Gear mean spiral angle βm2, rad.
    pub gear_spiral_angle: f64,
    /// Pinion mean spiral angle βm1, rad.
    pub pinion_spiral_angle: f64,
    /// Pressure angle: the normal's angle to the gear's pitch plane, rad.
    pub pressure_angle: f64,
    /// Directional rotation radius λy(1) of the pinion (eq. (1)), m.
    pub lambda1: f64,
    /// Directional rotation radius λy(2) of the gear (eq. (1)), m.
    pub lambda2: f64,
    /// The same from the blank-based construction (`hypoid_model::geometry`), m.
    pub today_point: [f64; 3],
    /// Its unit normal.
    pub today_normal: [f64; 3],
    /// Its βm2, rad.
    pub today_gear_spiral_angle: f64,
    /// Its βm1, rad.
    pub today_pinion_spiral_angle: f64,
    /// Its pressure angle, rad.
    pub today_pressure_angle: f64,
    /// Its λy(1), m.
    pub today_lambda1: f64,
    /// Its λy(2), m.
    pub today_lambda2: f64,
    /// Whether the analysed flank is the one driven in forward drive by
    /// `hypoid_model::geometry`'s rule (the pinion thrust away from its apex).
    pub analysed_flank_is_forward_drive: bool,
    /// Hand of the pinion's spiral: "left" or "right".
    pub pinion_hand: &'static str,
}

/// The result of a TCA run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TcaResult {
    /// The base pair's contacts along its sweep.
    pub(crate) base_path: Vec<PathPoint>,
    /// The sampled roll positions.
    pub cycle: Vec<CyclePoint>,
    /// Peak-to-peak unloaded TE over the sampled cycles, arcsec.
    pub unloaded_te_pp_arcsec: f64,
    /// Cycle-mean transmission ratio dφ₁/dφ₂ over the first mesh cycle.
    pub transmission_ratio: f64,
    /// Pinion roll angles of the pair transitions, rad.
    pub transitions: Vec<f64>,
    /// Roll angles (rad) with edge contact, and the edge.
    pub edge_contacts: Vec<(f64, Edge)>,
    /// Most iterations of a contact solve.
    pub iterations_max: usize,
    /// Mean iterations of a contact solve.
    pub iterations_mean: f64,
    /// Contact solves that failed from a start inside the blank.
    pub failures_inside: usize,
    /// Length of the base pair's path inside the blank, m.
    pub path_length: f64,
    /// Angle of the path's chord on the projected tooth, from the root line towards the
    /// top, deg (toe → heel).
    pub path_angle_deg: f64,
    /// The working path: the envelope's contact points over the first mesh cycle (what
    /// a pattern test would mark), length along the points of each pair's run, m, and
    /// its extent on the projected gear tooth [ξ_min, ξ_max, η_min, η_max], m.
    pub working_path_length: f64,
    /// [ξ_min, ξ_max, η_min, η_max] of the working path, m.
    pub working_extent: [f64; 4],
    /// The mean-point quantities, when the blank-based mesh was given.
    pub mean: Option<MeanPoint>,
    /// Contact ellipse at the mean-point contact.
    pub ellipse_at_mean: Option<Ellipse>,
    /// Worst meshing residual over the solved contacts (dimensionless).
    pub max_meshing_residual: f64,
    /// Worst deviation of a normal's length from 1.
    pub max_normal_error: f64,
}

impl GearSet {
    /// Where a solved contact lies on the projected gear tooth.
    pub(crate) fn path_point(&self, c: &Contact) -> PathPoint {
        let ratio = self.ratio();
        let gear_point = self.gear.point(c.x[3], c.x[4]);
        let (l, rho) = super::blank::BlankSection::axial(&gear_point);
        let (xi, eta) = self.blank.xi_eta(l, rho);
        let mut edge = self.blank.edge(xi, eta);
        if edge.is_none() && c.x[0] < 0.0 {
            edge = Some(Edge::PinionFillet);
        }
        let n = -c.normal;
        PathPoint {
            phi1: c.phi1,
            pair: c.pair,
            phi2: c.x[5],
            te: c.x[5] - c.phi1 / ratio,
            l,
            rho,
            xi,
            eta,
            s1: c.x[0],
            s2: c.x[3],
            edge,
            iterations: c.iterations,
            residual: c.residual,
            point: [c.point.x, c.point.y, c.point.z],
            normal: [n.x, n.y, n.z],
        }
    }
    fn fix(&self) -> Option<f64> {
        self.line_contact.then_some(self.mean.0)
    }
    /// The base pair (k = 0) followed from the mean-point contact both ways in roll.
    pub fn base_sweep(&self) -> Result<Vec<Contact>, TcaError> {
        let first = self
            .solve_contact(0, self.seed_phi1, &self.seed, self.fix())
            .ok_or_else(|| TcaError::NoSolution("no contact at the mean point's roll".into()))?;
        let b = &self.blank;
        let step = self.pinion_pitch() / 50.0;
        let mut out = vec![first];
        for dir in [-1.0, 1.0] {
            let mut prev = first;
            let mut prev2: Option<Contact> = None;
            for i in 1..=200 {
                let phi1 = self.seed_phi1 + dir * step * i as f64;
                let mut guess = prev.x;
                if let Some(p2) = prev2 {
                    guess = std::array::from_fn(|j| 2.0 * prev.x[j] - p2.x[j]);
                }
                let Some(c) = self.solve_contact(0, phi1, &guess, self.fix()) else { break };
                let pp = self.path_point(&c);
                let half = 0.5 * b.face_width;
                let margin = 3e-3;
                let far = pp.xi < b.mean_cone_distance - half - margin
                    || pp.xi > b.mean_cone_distance + half + margin
                    || pp.eta < -margin
                    || pp.eta > b.face_height(pp.xi) + margin;
                out.push(c);
                if far {
                    break;
                }
                prev2 = Some(prev);
                prev = c;
            }
        }
        out.sort_by(|a, b| a.phi1.total_cmp(&b.phi1));
        Ok(out)
    }
    fn guess_from(&self, base: &[Contact], phi: f64) -> Option<[f64; 6]> {
        let i = base.partition_point(|c| c.phi1 < phi);
        if i == 0 || i >= base.len() {
            return None;
        }
        let (a, b) = (&base[i - 1], &base[i]);
        let w = (phi - a.phi1) / (b.phi1 - a.phi1);
        Some(std::array::from_fn(|j| a.x[j] + w * (b.x[j] - a.x[j])))
    }
    /// Whether turning the gear forward closes the gap (then the gear's position is the
    /// least advanced pair contact, else the most advanced).
    fn closes_forward(&self, c: &Contact) -> bool {
        self.gear_axis.velocity(&c.point).dot(&c.normal) > 0.0
    }
    /// Contact ellipse of a solved contact.
    pub fn ellipse_at(&self, c: &Contact) -> Option<Ellipse> {
        let k = c.pair;
        let phi1 = c.phi1;
        let phi2 = c.x[5];
        let th_start = c.x[1];
        let pinion = move |s: f64, psi: f64| {
            let (th, _) = self.pinion.solve_theta(s, psi, th_start)?;
            let (p, n, _) = self.pinion_fixed(k, phi1, s, th, psi);
            Some((p, n))
        };
        let gear = move |s: f64, th: f64| {
            let (p, n, _, _) = self.gear_fixed(k, phi2, s, th);
            Some((p, n))
        };
        let n = c.normal;
        let (e1, e2) = tangent_basis(&n);
        let b1 = second_form(&pinion, (c.x[0], c.x[2]), (2e-5, 2e-5), (&n, &e1, &e2))?;
        let b2 = second_form(&gear, (c.x[3], c.x[4]), (2e-5, 2e-5), (&n, &e1, &e2))?;
        Some(ellipse(&b1, &b2, &e1, &e2, self.approach))
    }
    /// The whole analysis: base path, `cycles` mesh cycles at `positions` per cycle.
    pub fn run(
        &self,
        positions: usize,
        cycles: usize,
        today: Option<&MeanPointMesh>,
        ellipses: bool,
    ) -> Result<TcaResult, TcaError> {
        let base = self.base_sweep()?;
        self.run_with_base(&base, positions, cycles, today, ellipses)
    }
    /// [`GearSet::run`] with the base pair's sweep given (from [`GearSet::base_sweep`]).
    pub(crate) fn run_with_base(
        &self,
        base: &[Contact],
        positions: usize,
        cycles: usize,
        today: Option<&MeanPointMesh>,
        ellipses: bool,
    ) -> Result<TcaResult, TcaError> {
        let t = self.pinion_pitch();
        let start = self.seed_phi1 - 0.5 * t;
        let n_tot = positions * cycles;
        let closes = base.first().map(|c| self.closes_forward(c)).unwrap_or(true);
        let mut cycle = Vec::with_capacity(n_tot + 1);
        let mut stats = SolveStats::default();
        for j in 0..=n_tot {
            let phi1 = start + t * j as f64 / positions as f64;
            let cands = self.candidates(base, phi1, &mut stats);
            cycle.push(self.cycle_point(phi1, cands, closes, ellipses));
        }
        let tes: Vec<f64> = cycle.iter().filter_map(|c| c.te).collect();
        let (lo, hi) = tes.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let pp = if tes.is_empty() { f64::NAN } else { (hi - lo) * ARCSEC_PER_RAD };
        // Cycle-mean ratio from the first and the last position of the first cycle.
        let ratio = match (cycle.first().and_then(|c| c.contact), cycle.get(positions).and_then(|c| c.contact)) {
            (Some(a), Some(b)) => (b.phi1 - a.phi1) / (b.phi2 - a.phi2),
            _ => f64::NAN,
        };
        let transitions = transitions(&cycle);
        let edge_contacts = cycle.iter().filter_map(|c| c.edge_contact.map(|e| (c.phi1, e))).collect();
        let path: Vec<PathPoint> = base.iter().map(|c| self.path_point(c)).collect();
        let (path_length, path_angle_deg) = base_path_extent(&path);
        let (working_path_length, working_extent) = working_path(&cycle, positions);
        let first =
            base.iter().min_by(|a, b| (a.phi1 - self.seed_phi1).abs().total_cmp(&(b.phi1 - self.seed_phi1).abs()));
        let mean = first.zip(today).map(|(c, t)| self.mean_point(c, t));
        let ellipse_at_mean = first.and_then(|c| self.ellipse_at(c));
        Ok(TcaResult {
            base_path: path,
            cycle,
            unloaded_te_pp_arcsec: pp,
            transmission_ratio: ratio,
            transitions,
            edge_contacts,
            iterations_max: stats.it_max,
            iterations_mean: stats.it_sum as f64 / stats.it_n.max(1) as f64,
            failures_inside: stats.failures,
            path_length,
            path_angle_deg,
            working_path_length,
            working_extent,
            mean,
            ellipse_at_mean,
            max_meshing_residual: stats.max_res,
            max_normal_error: stats.max_nerr,
        })
    }
    /// The contacts of the pairs k = −3…3 at pinion roll `phi1`, each started from the
    /// base pair's sweep shifted by k pitches; the solver's figures go into `stats`.
    fn candidates(&self, base: &[Contact], phi1: f64, stats: &mut SolveStats) -> Vec<(Contact, PathPoint)> {
        let t = self.pinion_pitch();
        let mut cands: Vec<(Contact, PathPoint)> = vec![];
        for k in -3i32..=3 {
            let Some(mut g) = self.guess_from(base, phi1 + k as f64 * t) else { continue };
            g[5] -= k as f64 * self.gear_pitch();
            match self.solve_contact(k, phi1, &g, self.fix()) {
                Some(c) => {
                    stats.it_max = stats.it_max.max(c.iterations);
                    stats.it_sum += c.iterations;
                    stats.it_n += 1;
                    let (_, n1, f) = self.pinion_fixed(k, phi1, c.x[0], c.x[1], c.x[2]);
                    stats.max_res = stats.max_res.max(f.abs());
                    stats.max_nerr = stats.max_nerr.max((n1.norm() - 1.0).abs()).max((c.normal.norm() - 1.0).abs());
                    cands.push((c, self.path_point(&c)));
                }
                None => {
                    // A failure counts only if the start lay inside the blank.
                    let (p, _, _, _) = self.gear_fixed(0, 0.0, g[3], g[4]);
                    let (l, r) = super::blank::BlankSection::axial(&p);
                    let (xi, eta) = self.blank.xi_eta(l, r);
                    if self.blank.edge(xi, eta).is_none() {
                        stats.failures += 1;
                    }
                }
            }
        }
        cands
    }
    /// The roll position `phi1` from its candidate contacts: the pair in contact is the
    /// envelope of those inside the blank (least advanced gear when turning it forward
    /// closes the gap, `closes`, else most advanced); an edge contact is a pair on an
    /// edge ahead of it.
    fn cycle_point(&self, phi1: f64, cands: Vec<(Contact, PathPoint)>, closes: bool, ellipses: bool) -> CyclePoint {
        // A pair is ahead of another by more than TOL (rad), against round-off when
        // two pairs touch at once (zero-TE sets).
        const TOL: f64 = 1e-10;
        let better = |a: f64, b: f64| if closes { a < b } else { a > b };
        let ahead = |a: f64, b: f64| if closes { a < b - TOL } else { a > b + TOL };
        let inside: Vec<&(Contact, PathPoint)> = cands.iter().filter(|c| c.1.edge.is_none()).collect();
        let env = inside.iter().fold(None::<&(Contact, PathPoint)>, |acc, c| match acc {
            Some(a) if !better(c.1.te, a.1.te) => Some(a),
            _ => Some(c),
        });
        let edge_contact = cands
            .iter()
            .filter(|c| c.1.edge.is_some())
            .filter(|c| env.is_none_or(|e| ahead(c.1.te, e.1.te)))
            .map(|c| c.1.edge)
            .next()
            .flatten();
        let ell = if ellipses { env.and_then(|e| self.ellipse_at(&e.0)) } else { None };
        CyclePoint {
            phi1,
            te: env.map(|e| e.1.te),
            contact: env.map(|e| e.1),
            ellipse: ell,
            pairs_inside: inside.len(),
            edge_contact,
            candidates: cands.iter().map(|c| (c.0.pair, c.1.te, c.1.edge)).collect(),
        }
    }
    /// Mean-point quantities at the contact `c` (the mean-point contact of the base pair).
    pub fn mean_point(&self, c: &Contact, t: &MeanPointMesh) -> MeanPoint {
        let p = c.point;
        let n = -c.normal; // force of the pinion on the gear
        let (d1, d2) = t.pitch_angles;
        let rh2 = V3::new(p.x, p.y, 0.0).normalize();
        let g2 = d2.sin() * rh2 + d2.cos() * V3::z();
        let m2 = -d2.cos() * rh2 + d2.sin() * V3::z();
        let tau = n.cross(&m2).normalize();
        let o1 = self.pinion_axis.origin;
        let rh1 = V3::new(0.0, p.y - o1.y, p.z).normalize();
        let g1 = d1.sin() * rh1 + d1.cos() * V3::x();
        let beta2 = tau.dot(&g2).abs().min(1.0).acos();
        let beta1 = tau.dot(&g1).abs().min(1.0).acos();
        let alpha = n.dot(&m2).abs().min(1.0).asin();
        let lambda1 = self.pinion_axis.dir.dot(&(p - o1).cross(&n));
        let lambda2 = self.gear_axis.dir.dot(&p.cross(&n));
        // geometry.rs has the pinion at y = +a: mirror y for the comparison otherwise.
        let mirror = |v: V3| if self.offset_y < 0.0 { V3::new(v.x, -v.y, v.z) } else { v };
        let (pm, nm) = (mirror(p), mirror(n));
        // Forward drive (geometry.rs): the pinion is thrust away from its apex, i.e. the
        // force on the gear has n·x < 0 ... with the pinion turning in our sense.
        let forward = n.x < 0.0;
        let tau_out = if tau.x > 0.0 { tau } else { -tau };
        let r1 = p - o1;
        let lh = tau_out.dot(&V3::x().cross(&r1)) < 0.0;
        let lh = if self.offset_y < 0.0 { !lh } else { lh };
        let _ = lh;
        MeanPoint {
            point: [pm.x, pm.y, pm.z],
            normal: [nm.x, nm.y, nm.z],
            gear_spiral_angle: beta2,
            pinion_spiral_angle: beta1,
            pressure_angle: alpha,
            lambda1,
            lambda2,
            today_point: [t.point.x, t.point.y, t.point.z],
            today_normal: [t.normal.x, t.normal.y, t.normal.z],
            today_gear_spiral_angle: t.spiral_angles.1,
            today_pinion_spiral_angle: t.spiral_angles.0,
            today_pressure_angle: t.normal.dot(&t.pitch_normal).abs().min(1.0).asin(),
            today_lambda1: t.lambda1(),
            today_lambda2: t.lambda2(),
            analysed_flank_is_forward_drive: forward,
            pinion_hand: if tau_out.dot(&V3::x().cross(&r1)) < 0.0 { "left" } else { "right" },
        }
    }
}

/// The contact solver's figures over the roll positions of [`GearSet::run`].
#[derive(Default)]
struct SolveStats {
    /// Most iterations of one contact, their sum and the contacts solved.
    it_max: usize,
    it_sum: usize,
    it_n: usize,
    /// Contacts not found from a start inside the blank.
    failures: usize,
    /// Largest meshing-equation residual and largest |‖n‖ − 1| of the normals.
    max_res: f64,
    max_nerr: f64,
}

/// The rolls at which the pair in contact changes and the old one has left the blank
/// or fallen behind by more than 1e-10 rad (not a round-off flip between two pairs
/// touching at once).
fn transitions(cycle: &[CyclePoint]) -> Vec<f64> {
    let mut transitions = vec![];
    let mut current: Option<i32> = None;
    for c in cycle {
        let (Some(p), Some(te)) = (c.contact, c.te) else { continue };
        match current {
            Some(k) if k != p.pair => {
                let old = c.candidates.iter().find(|x| x.0 == k && x.2.is_none());
                if old.is_none_or(|o| (o.1 - te).abs() > 1e-10) {
                    transitions.push(c.phi1);
                    current = Some(p.pair);
                }
            }
            None => current = Some(p.pair),
            _ => {}
        }
    }
    transitions
}

/// Length (m) and angle (degrees, in the (ξ, η) plane of the blank) of the base pair's
/// path over its points inside the blank.
fn base_path_extent(path: &[PathPoint]) -> (f64, f64) {
    let inside: Vec<&PathPoint> = path.iter().filter(|p| p.edge.is_none()).collect();
    let path_length = inside.windows(2).map(|w| (V3::from(w[1].point) - V3::from(w[0].point)).norm()).sum();
    let path_angle_deg = match (inside.first(), inside.last()) {
        (Some(a), Some(b)) => {
            let (dx, de) = if b.xi >= a.xi { (b.xi - a.xi, b.eta - a.eta) } else { (a.xi - b.xi, a.eta - b.eta) };
            de.atan2(dx).to_degrees()
        }
        _ => f64::NAN,
    };
    (path_length, path_angle_deg)
}

/// Over the first mesh cycle (`positions` + 1 rolls): the length of the path of the
/// pairs in contact (summed while one pair stays in contact) and its extent
/// [ξ min, ξ max, η min, η max].
fn working_path(cycle: &[CyclePoint], positions: usize) -> (f64, [f64; 4]) {
    let mut working_path_length = 0.0;
    let mut working_extent = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    let mut last: Option<PathPoint> = None;
    for p in cycle.iter().take(positions + 1).filter_map(|c| c.contact) {
        if let Some(q) = last.filter(|q| q.pair == p.pair) {
            working_path_length += (V3::from(p.point) - V3::from(q.point)).norm();
        }
        working_extent = [
            working_extent[0].min(p.xi),
            working_extent[1].max(p.xi),
            working_extent[2].min(p.eta),
            working_extent[3].max(p.eta),
        ];
        last = Some(p);
    }
    (working_path_length, working_extent)
}

impl GearSet {
    /// (L, ρ) on the gear's axial section of a fixed-frame point of contact `c`.
    pub fn gear_section(&self, c: &PathPoint, p: &V3) -> (f64, f64) {
        let place = self.gear_axis.motion(c.phi2).then(&self.gear_axis.motion(self.gear_pitch() * c.pair as f64));
        super::blank::BlankSection::axial(&place.inverse().point(p))
    }
    /// (x along the pinion axis, ρ) on the pinion's axial section of a fixed-frame point.
    pub fn pinion_section(&self, c: &PathPoint, p: &V3) -> (f64, f64) {
        let place = self
            .pinion_axis
            .motion(c.phi1)
            .then(&self.pinion_axis.motion(self.pinion_pitch() * c.pair as f64))
            .then(&self.pinion_body);
        super::blank::BlankSection::axial(&place.inverse().point(p))
    }
    /// Points of the contact ellipse around contact `c` (fixed frame); an unbounded axis
    /// (line contact) is cut at `clip`.
    pub fn ellipse_outline(&self, c: &PathPoint, e: &Ellipse, clip: f64) -> Vec<V3> {
        let p = V3::from(c.point);
        let (a, b) = (e.semi_axes[0].min(clip), e.semi_axes[1].min(clip));
        let (da, db) = (V3::from(e.major_dir), V3::from(e.minor_dir));
        (0..=48)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / 48.0;
                p + da * (a * t.cos()) + db * (b * t.sin())
            })
            .collect()
    }
}
