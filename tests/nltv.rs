//! The time-varying mesh model (NLTV): its tables, its agreement with the time-invariant
//! model when the tables are constant, and the default tables' properties.

use std::sync::Arc;

use hypoid_config as config;
use hypoid_model::backlash::Contact;
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::mesh_table::{ch, Flank, MeshRow, MeshTables, TvMesh};
use hypoid_model::params::ModelParams;
use hypoid_model::simulator::{Sample, SimConfig, Simulator};

fn params() -> ModelParams {
    config::default_params().expect("params")
}

/// Tables that are constant in roll angle: the mean-point vectors and each level's km.
fn constant_tables(p: &ModelParams) -> MeshTables {
    let g = hypoid_model::geometry::mean_point_mesh(&p.blank).expect("geometry");
    let arr = |v: &nalgebra::Vector6<f64>| [v[0], v[1], v[2], v[3], v[4], v[5]];
    let period = std::f64::consts::TAU / p.blank.pinion_teeth as f64;
    let mut rows = vec![];
    for l in &p.mesh.levels {
        for i in 0..64 {
            rows.push(MeshRow {
                flank: Flank::Drive,
                torque: l.torque,
                roll_angle: period * i as f64 / 64.0,
                h1: arr(&g.h1),
                h2: arr(&g.h2),
                g1: arr(&g.g1),
                g2: arr(&g.g2),
                km: l.stiffness,
                el: 0.0,
                pairs: 1,
                line: 0,
            });
        }
    }
    MeshTables::from_rows(rows, p.blank.pinion_teeth, 2).expect("constant tables")
}

/// `fixed`: Some(h) for the fixed-step solver (identical steps in both runs compared).
fn run(
    p: &ModelParams,
    kind: ModelKind,
    torque: f64,
    mesh_hz: f64,
    t_end: f64,
    perturb: f64,
    fixed: Option<f64>,
) -> Vec<Sample> {
    let lte_of = torque;
    let pair = GearPair::new(p).expect("pair");
    let lte = pair.mesh.at_torque(lte_of).lte;
    let mut control = config::step_control(&config::default_map()).expect("solver");
    control.fixed = fixed;
    let speed = std::f64::consts::TAU * mesh_hz / p.blank.pinion_teeth as f64;
    let mut sim =
        Simulator::new(pair, SimConfig { kind, torque, speed, sample_rate: 20_000.0, control }).expect("simulator");
    sim.override_lte(Some(lte));
    sim.reset_to_equilibrium();
    if perturb != 0.0 {
        let y = *sim.state() * (1.0 + perturb);
        sim.set_state(y);
    }
    let mut out = vec![];
    sim.advance(t_end, |s| out.push(*s)).expect("advance");
    out
}

#[test]
fn constant_tables_reproduce_the_time_invariant_model() {
    let mut p = params();
    p.mesh.tables = Some(Arc::new(constant_tables(&p)));
    // 150 N·m sits between two levels (km interpolated); 1440 Hz separates at light load.
    // LTE ×8 of the 113 N·m level drives the mesh into back-side contact too.
    let scaled = |k: f64| {
        let mut q = p.clone();
        for l in &mut q.mesh.levels {
            l.lte.cos.iter_mut().chain(l.lte.sin.iter_mut()).for_each(|c| *c *= k);
        }
        q
    };
    let (medium, strong) = (scaled(2.0), scaled(8.0));
    // The adaptive solver in a regular separating motion; the fixed-step solver where
    // back-side impacts make the motion sensitive (so both runs take the same steps and
    // only the right-hand sides' round-off differs).
    for (p, torque, hz, want_back, fixed) in
        [(&medium, 150.0, 1440.0, false, None), (&strong, 113.0, 1450.0, true, Some(1e-6))]
    {
        let a = run(p, ModelKind::Nlti, torque, hz, 0.05, 0.0, fixed);
        let b = run(p, ModelKind::Nltv, torque, hz, 0.05, 0.0, fixed);
        // The time-invariant model against itself from a state perturbed by ±1e-15 and
        // 2e-15: how fast round-off grows in this motion (impacts make it grow; in the
        // adaptive runs a step accepted in one run and rejected in the other does too).
        // One perturbation alone can miss it: at 150 N·m, 1440 Hz the +1e-15 run grows to
        // 1.8e-13 while NLTV − NLTI is 2.8e-10 (measured with the issue-13 angles).
        let perturbed: Vec<Vec<Sample>> =
            [1e-15, -1e-15, 2e-15].iter().map(|&e| run(p, ModelKind::Nlti, torque, hz, 0.05, e, fixed)).collect();
        assert_eq!(a.len(), b.len());
        assert!(perturbed.iter().all(|c| c.len() == a.len()));
        let scale = a.iter().map(|s| s.mesh_force.abs()).fold(0.0, f64::max);
        let dte_scale = a.iter().map(|s| s.dte.abs()).fold(0.0, f64::max);
        let (mut worst, mut growth) = ((0.0f64, 0.0f64), 0.0f64);
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(x.contact, y.contact, "contact state at t = {}", x.t);
            worst.0 = worst.0.max((x.mesh_force - y.mesh_force).abs() / scale);
            worst.1 = worst.1.max((x.dte - y.dte).abs() / dte_scale);
            for c in &perturbed {
                growth = growth.max((x.mesh_force - c[i].mesh_force).abs() / scale);
            }
        }
        let separated = a.iter().filter(|s| s.contact == Contact::Separated).count();
        let back = a.iter().filter(|s| s.contact == Contact::BackSide).count();
        println!(
            "{torque} N·m {hz} Hz: separated {separated}, back side {back} of {} samples; NLTV − NLTI worst relative \
             difference: force {:.2e}, DTE {:.2e}; NLTI vs itself perturbed by ±1e-15, 2e-15: {growth:.2e}",
            a.len(),
            worst.0,
            worst.1
        );
        assert!(separated > 0, "the case should separate");
        assert_eq!(back > 0, want_back, "back-side contact");
        // Agreement to 1e-12, or to the growth of round-off itself where impacts amplify it.
        let bound = 1e-12f64.max(10.0 * growth);
        assert!(
            worst.0 < bound && worst.1 < bound,
            "NLTV with constant tables differs from NLTI: {worst:?} (bound {bound:.1e})"
        );
    }
}

#[test]
fn default_tables_have_the_papers_qualitative_features() {
    let p = params();
    let pair = GearPair::new(&p).expect("pair");
    let t = &pair.tables;
    assert!(!t.coast_mirrored);
    assert!(t.knots.len() >= 64);
    assert_eq!(t.drive.torques, vec![113.0, 226.0, 509.0, 790.0]);
    let u = p.blank.gear_teeth as f64 / p.blank.pinion_teeth as f64;
    let mut spread = vec![];
    for (k, level) in p.mesh.levels.iter().enumerate() {
        // km's cycle mean is the level's (Table 2 calibration).
        let mean_km = t.drive.means[k][ch::KM];
        assert!((mean_km / level.stiffness - 1.0).abs() < 1e-3, "{mean_km} vs {}", level.stiffness);
        // One and two pairs alternate (Fig. 7).
        let pairs = &t.drive.pairs[k];
        assert!(pairs.contains(&1) && pairs.contains(&2) && pairs.iter().all(|&n| n == 1 || n == 2));
        let rows: Vec<&MeshRow> =
            t.rows.iter().filter(|r| r.flank == Flank::Drive && r.torque == level.torque).collect();
        for r in &rows {
            // Conjugacy holds at every node: λ2/λ1 = z2/z1.
            assert!((r.h2[4] / r.h1[4] - u).abs() < 1e-9, "ratio {}", r.h2[4] / r.h1[4]);
        }
        let l1: Vec<f64> = rows.iter().map(|r| r.h1[4]).collect();
        let (lo, hi) = l1.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        spread.push(hi - lo);
    }
    println!("λy(1) peak-to-peak per level: {spread:?} m");
    // Larger variation at light load (Fig. 6).
    assert!(spread[0] > 1.2 * spread[2], "{spread:?}");
    // Coast flank: its own (smaller) pressure angle, negative radii, softer.
    let c = t.rows.iter().find(|r| r.flank == Flank::Coast).expect("coast rows");
    assert!(c.h1[4] < 0.0 && c.h2[4] < 0.0);
    assert!((t.coast.means[0][ch::KM] / t.drive.means[0][ch::KM] - p.mesh.contact.coast_stiffness_ratio).abs() < 1e-9);
}

#[test]
fn blended_tables_interpolate_torque_linearly_and_wrap_smoothly() {
    let p = params();
    let pair = GearPair::new(&p).expect("pair");
    let mut tv = TvMesh::new(pair.tables.clone(), 113.0);
    let z1 = p.blank.pinion_teeth as f64;
    // Exact at the nodes (to the round-off of turning a roll angle into a mesh phase and back).
    for (i, r) in pair.tables.rows.iter().filter(|r| r.flank == Flank::Drive && r.torque == 113.0).enumerate() {
        let a = tv.eval_all(Flank::Drive, r.roll_angle * z1, true);
        // (The spline itself is bit-exact at its knots: see physics::spline's unit test.)
        assert!((a[ch::KM].0 / r.km - 1.0).abs() < 1e-13, "node {i}: {} vs {}", a[ch::KM].0, r.km);
        assert!((a[ch::L1].0 / r.h1[4] - 1.0).abs() < 1e-13, "node {i}");
        assert!((a[ch::EL].0 - r.el).abs() < 1e-13 * 1e-6, "node {i}");
    }
    // C1 across the wrap of the cycle (phase 2π ≡ 0).
    let tau = std::f64::consts::TAU;
    let a = tv.eval_all(Flank::Drive, tau - 1e-9, true);
    let b = tv.eval_all(Flank::Drive, tau + 1e-9, true);
    for c in 0..ch::ALL {
        let scale = a[c].0.abs().max(1e-9);
        assert!((a[c].0 - b[c].0).abs() < 1e-6 * scale, "channel {c} value");
        assert!((a[c].1 - b[c].1).abs() < 1e-4 * scale.max(a[c].1.abs()), "channel {c} slope {} {}", a[c].1, b[c].1);
    }
    // Torque: halfway between 226 and 509 N·m is the mean of the two.
    tv.retorque(226.0);
    let a = tv.eval_all(Flank::Drive, 1.234, true);
    tv.retorque(509.0);
    let b = tv.eval_all(Flank::Drive, 1.234, true);
    tv.retorque(0.5 * (226.0 + 509.0));
    let m = tv.eval_all(Flank::Drive, 1.234, true);
    for c in 0..ch::ALL {
        assert!((m[c].0 - 0.5 * (a[c].0 + b[c].0)).abs() <= 1e-12 * a[c].0.abs().max(1e-6));
    }
}

#[test]
fn nltv_statics_and_friction() {
    // At low speed the mean mesh force is the mean of W0 = T1/Λ1(φ), with and without μ.
    for mu in [0.0, 0.05] {
        let mut p = params();
        p.mesh.friction = mu;
        let pair = GearPair::new(&p).expect("pair");
        let control = config::step_control(&config::default_map()).expect("solver");
        let speed = std::f64::consts::TAU * 20.0 / 10.0;
        let mut sim = Simulator::new(
            pair,
            SimConfig { kind: ModelKind::Nltv, torque: 509.0, speed, sample_rate: 2000.0, control },
        )
        .expect("simulator");
        sim.advance(0.5, |_| {}).expect("settle");
        let mut f = vec![];
        let mut w0 = vec![];
        sim.advance(1.5, |s| {
            f.push(s.mesh_force);
            w0.push(s.static_force);
        })
        .expect("advance");
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let rel = (mean(&f) / mean(&w0) - 1.0).abs();
        println!(
            "μ = {mu}: mean mesh force {:.3} N, mean W0 {:.3} N, relative difference {rel:.2e}",
            mean(&f),
            mean(&w0)
        );
        assert!(rel < 2e-4, "μ = {mu}: {rel}");
        // W0 is instantaneous: its mean differs from T1 over the mean radius.
        let pair = GearPair::new(&p).expect("pair");
        let m = &pair.tables.drive.means[2];
        let w_of_means = 509.0 / (m[ch::L1] + mu * m[ch::T1]);
        assert!((mean(&w0) / w_of_means - 1.0).abs() > 3e-4, "{} vs {w_of_means}", mean(&w0));
        if mu > 0.0 {
            // Friction changes W0 = T1/(λ1 + μτ1): a different mean from the frictionless one.
            let p0 = params();
            let t0 = GearPair::new(&p0).expect("pair").tables.clone();
            let lam = t0.drive.means[2][ch::L1];
            assert!((mean(&w0) - 509.0 / lam).abs() > 1.0, "friction had no effect on W0");
        }
    }
}

#[test]
fn nltv_spectrum_carries_the_mesh_harmonics_at_509_nm_without_separation() {
    // Fig. 9: the time-varying mesh adds mesh harmonics the LTE series does not have
    // (it has three), and at 509 N·m the teeth stay in contact (Fig. 10).
    use hypoid_analysis::spectrum::{steady_spectrum, Output};
    let p = params();
    let pair = GearPair::new(&p).expect("pair");
    let control = config::step_control(&config::default_map()).expect("solver");
    let spectrum = |kind| {
        let sim = SimConfig { kind, torque: 509.0, speed: 100.0, sample_rate: 1000.0, control };
        steady_spectrum(&pair, sim, 340.0, Output::MeshForce, 300.0, 32, 64).expect("spectrum")
    };
    let (tv, ti) = (spectrum(ModelKind::Nltv), spectrum(ModelKind::Nlti));
    let high = |s: &hypoid_analysis::spectrum::Spectrum| (4..=6).map(|k| s.at_order(k as f64)).fold(0.0, f64::max);
    println!(
        "orders 1–6 NLTV {:?}\norders 1–6 NLTI {:?}",
        (1..=6).map(|k| tv.at_order(k as f64).round()).collect::<Vec<_>>(),
        (1..=6).map(|k| ti.at_order(k as f64)).collect::<Vec<_>>()
    );
    assert!(high(&ti) < 1.0, "NLTI has only the LTE's three harmonics: {}", high(&ti));
    assert!(high(&tv) > 50.0, "NLTV shows mesh harmonics above the third: {}", high(&tv));
    assert!(tv.at_order(1.0) > ti.at_order(1.0), "the time-varying mesh responds more (Fig. 8)");
    // No separation: the mesh force never reaches zero.
    let sim = SimConfig { kind: ModelKind::Nltv, torque: 509.0, speed: 100.0, sample_rate: 1000.0, control };
    let s = hypoid_analysis::spectrum::steady_samples(&pair, sim, 340.0, 300.0, 32, 64).expect("samples");
    assert!(s.iter().all(|x| x.contact == Contact::DriveSide && x.mesh_force > 0.0));
}

fn run_plain(p: &ModelParams, kind: ModelKind, torque: f64, mesh_hz: f64, t_end: f64) -> Vec<Sample> {
    run_plain_with(p, kind, torque, mesh_hz, t_end, None)
}

fn run_plain_with(
    p: &ModelParams,
    kind: ModelKind,
    torque: f64,
    mesh_hz: f64,
    t_end: f64,
    fixed: Option<f64>,
) -> Vec<Sample> {
    let pair = GearPair::new(p).expect("pair");
    let mut control = config::step_control(&config::default_map()).expect("solver");
    control.fixed = fixed;
    let speed = std::f64::consts::TAU * mesh_hz / p.blank.pinion_teeth as f64;
    let mut sim =
        Simulator::new(pair, SimConfig { kind, torque, speed, sample_rate: 20_000.0, control }).expect("simulator");
    let mut out = vec![];
    sim.advance(t_end, |s| out.push(*s)).expect("advance");
    out
}

#[test]
fn coast_driving_mirrors_drive_when_the_coast_flank_is_the_mirror_image() {
    // NLTI's coast flank is the drive flank mirrored, with the same LTE: driving with −T
    // must give the mirror image of +T about the middle of the backlash (δd → −δd − b_c),
    // forces negated, the flanks' roles swapped.
    let p = params();
    let bc = p.mesh.backlash;
    for (torque, hz) in [(226.0, 1000.0), (113.0, 1440.0)] {
        // Fixed steps: the adaptive error norm sees |a2| and |−a2 − b_c| differently.
        let a = run_plain_with(&p, ModelKind::Nlti, torque, hz, 0.05, Some(1e-6));
        let b = run_plain_with(&p, ModelKind::Nlti, -torque, hz, 0.05, Some(1e-6));
        let scale = a.iter().map(|s| s.mesh_force.abs()).fold(0.0, f64::max);
        let swapped = |c: Contact| match c {
            Contact::DriveSide => Contact::BackSide,
            Contact::BackSide => Contact::DriveSide,
            Contact::Separated => Contact::Separated,
        };
        let mut worst = 0.0f64;
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(swapped(x.contact), y.contact, "t = {}", x.t);
            worst = worst.max((x.mesh_force + y.mesh_force).abs() / scale);
            worst = worst.max((x.dte + y.dte + bc).abs() / bc);
            worst = worst.max((x.lte + y.lte + bc).abs() / bc);
            worst = worst.max((x.pinion_bearing[0] + y.pinion_bearing[0]).abs() / scale);
        }
        let separated = a.iter().filter(|s| s.contact == Contact::Separated).count();
        println!("±{torque} N·m at {hz} Hz: worst mirror mismatch {worst:.2e} ({separated} separated samples)");
        assert!(worst < 1e-9, "{worst}");
        assert!(a.iter().any(|x| x.contact == Contact::DriveSide), "the +T run rests on the drive flank");
        assert!(b[10].mesh_force < 0.0 && b[10].static_force < 0.0, "coast load is negative along the drive line");
    }
}

#[test]
fn coast_driving_loads_the_coast_flank_with_its_own_characteristics() {
    let p = params();
    let pair = GearPair::new(&p).expect("pair");
    let c0 = pair.tables.coast.means[2][ch::L1];
    let d0 = pair.tables.drive.means[2][ch::L1];
    // At low speed the coast flank carries 509 N·m: contact BACK_SIDE throughout, mean
    // force = mean of −W0 = T1/λc1(φ) along the drive line, different from the drive
    // flank's because the coast flank has its own radii.
    let s = run_plain(&p, ModelKind::Nltv, -509.0, 20.0, 1.0);
    let tail = &s[s.len() / 2..];
    assert!(tail.iter().all(|x| x.contact == Contact::BackSide), "coast flank engaged");
    let mean = |f: &dyn Fn(&Sample) -> f64| tail.iter().map(f).sum::<f64>() / tail.len() as f64;
    let (f, w) = (mean(&|x| x.mesh_force), mean(&|x| x.static_force));
    println!(
        "coast 509 N·m: mean force {f:.1} N, mean static {w:.1} N; 509/λ̄c1 = {:.1} N, 509/λ̄1 = {:.1} N",
        509.0 / c0,
        509.0 / d0
    );
    assert!((f / w - 1.0).abs() < 2e-4, "{f} vs {w}");
    assert!((w - 509.0 / c0).abs() < 0.01 * w.abs(), "static force from the coast radii");
    assert!((w.abs() - 509.0 / d0).abs() > 100.0, "not the drive flank's W0");
    // The DTE follows the coast flank's loaded TE: δ − eL stays a small fraction of eL's
    // variation at this low speed (a sign error would make it about as large).
    let (lo, hi) = tail.iter().fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x.lte), b.max(x.lte)));
    let rel = mean(&|x| (x.dte - x.lte).abs());
    println!("coast: mean |dte − lte| {rel:.3e} m, eL peak-to-peak {:.3e} m", hi - lo);
    assert!(hi - lo > 1e-7 && rel < 0.1 * (hi - lo), "{rel} vs {}", hi - lo);
    // At rest under coast the pinion has crossed the backlash: DTE ≈ −b_c − W0/kc.
    let dte_mean = mean(&|x| x.dte);
    assert!(dte_mean < -p.mesh.backlash, "DTE {dte_mean} m: the coast flank is b_c behind the drive flank");
}

#[test]
fn written_tables_load_back_to_the_same_simulation() {
    // `mesh-tables --out` then `mesh.tables: FILE` must be the built-in default exactly.
    let p = params();
    let pair = GearPair::new(&p).expect("pair");
    let text = hypoid_config::mesh_file::write_rows(&pair.tables.rows, "round trip");
    let loaded = hypoid_config::mesh_file::parse_tables(&text, "rt.csv", p.blank.pinion_teeth).expect("parse");
    assert_eq!(&loaded.drive, &pair.tables.drive);
    assert_eq!(&loaded.coast, &pair.tables.coast);
    let mut q = p.clone();
    q.mesh.tables = Some(Arc::new(loaded));
    let a = run_plain(&p, ModelKind::Nltv, 113.0, 1440.0, 0.02);
    let b = run_plain(&q, ModelKind::Nltv, 113.0, 1440.0, 0.02);
    assert_eq!(a, b);
}

#[test]
fn a_torque_reversal_crosses_the_backlash() {
    // Drive → coast at t = 0.05 s: the drive flank unloads, the pinion travels through the
    // backlash (separated), then the coast flank takes the load, for both models.
    let p = params();
    for kind in [ModelKind::Nlti, ModelKind::Nltv] {
        let pair = GearPair::new(&p).expect("pair");
        let control = config::step_control(&config::default_map()).expect("solver");
        let speed = std::f64::consts::TAU * 300.0 / 10.0;
        let mut sim = Simulator::new(pair, SimConfig { kind, torque: 226.0, speed, sample_rate: 20_000.0, control })
            .expect("sim");
        sim.advance(0.05, |_| {}).expect("drive");
        assert_eq!(sim.contact(), Contact::DriveSide);
        let dte_drive = sim.sample_now().dte;
        sim.set_torque(-226.0).expect("coast");
        let mut s = vec![];
        sim.advance(0.3, |x| s.push(*x)).expect("coast");
        let first_back = s.iter().position(|x| x.contact == Contact::BackSide).expect("reaches the coast flank");
        let separated = s[..first_back].iter().filter(|x| x.contact == Contact::Separated).count();
        let travel_s = s[first_back].t - 0.05;
        let tail = &s[s.len() - 2000..];
        let mean_f = tail.iter().map(|x| x.mesh_force).sum::<f64>() / tail.len() as f64;
        let mean_w = tail.iter().map(|x| x.static_force).sum::<f64>() / tail.len() as f64;
        let dte_coast = tail.iter().map(|x| x.dte).sum::<f64>() / tail.len() as f64;
        println!(
            "{kind:?}: {separated} separated samples, coast flank reached after {:.2} ms; DTE {dte_drive:.3e} → {dte_coast:.3e} m; last 0.1 s mean force {mean_f:.0} N (static {mean_w:.0} N)",
            travel_s * 1e3
        );
        assert!(separated > 0, "the pinion must cross the backlash before the coast flank is hit");
        assert!(dte_drive - dte_coast > p.mesh.backlash, "the DTE moves through the backlash");
        assert!((mean_f / mean_w - 1.0).abs() < 0.05, "the coast flank carries the load: {mean_f} vs {mean_w}");
    }
}
