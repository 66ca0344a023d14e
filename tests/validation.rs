//! The physics core's validation checks, held to their thresholds (issue: physics core).
//! `hypoid_dynamics validate` reports the same numbers in docs/validation-report.md.

use hypoid_analysis::table2::compare;
use hypoid_analysis::validation::*;
use hypoid_config as config;
use hypoid_model::dynamics::{GearPair, ModelKind};

fn pair() -> GearPair {
    GearPair::new(&config::default_params().expect("default params")).expect("geometry")
}

fn control() -> hypoid_model::integrator::StepControl {
    config::step_control(&config::default_map()).expect("solver params")
}

#[test]
fn clearance_oscillator_order_and_switch_times() {
    let r = clearance_oscillator().expect("solver");
    assert!(r.order_from_steps > 4.5 && r.order_from_steps < 6.0, "order {}", r.order_from_steps);
    assert!(r.error_vs_tol_slope > 0.8 && r.error_vs_tol_slope < 1.2, "{}", r.error_vs_tol_slope);
    assert!(r.fixed_order > 4.3 && r.fixed_order < 5.7, "fixed-step order {}", r.fixed_order);
    assert!(r.switches >= 40, "{}", r.switches);
    assert!(r.max_switch_time_error < 1e-9, "switch time error {:e} s", r.max_switch_time_error);
}

#[test]
fn linear_chain_order_and_energy() {
    let r = linear_chain().expect("solver");
    assert!(r.order_from_steps > 4.5 && r.order_from_steps < 5.5, "order {}", r.order_from_steps);
    assert!(r.energy_drift < 1e-8, "energy drift {:e}", r.energy_drift);
    assert!(r.runs.last().map(|x| x.1).unwrap_or(1.0) < 1e-7);
}

#[test]
fn forced_response_matches_frequency_domain() {
    let freqs: Vec<f64> = (0..20).map(|i| 100.0 + 100.0 * i as f64).collect();
    let r = forced_response(&pair(), 226.0, &freqs, control()).expect("solver");
    assert_eq!(r.len(), 20);
    for p in &r {
        assert!(p.error_percent.abs() < 1.0, "{} Hz: {} vs {}", p.mesh_hz, p.time_domain, p.frequency_domain);
    }
}

#[test]
fn mean_mesh_force_equals_w0() {
    for s in statics(&pair(), control()).expect("solver") {
        assert!(s.error_percent.abs() < 0.1, "{} N·m: {} vs {}", s.torque, s.mean_force, s.w0);
        // W0 = T1/λy(1) with μ = 0.
        let l1 = pair().mesh.at_torque(s.torque).lambda1;
        assert!((s.w0 - s.torque / l1).abs() < 1e-9 * s.w0);
    }
}

#[test]
fn table2_within_five_percent_with_shared_coordinates() {
    let c = compare(&pair());
    assert_eq!(c.len(), 27);
    for x in &c {
        assert!(
            x.error_percent.abs() < 5.0,
            "mode {} at {} N·m: {:.1} vs {:.1}",
            x.index,
            x.torque_nm,
            x.ours_hz,
            x.paper_hz
        );
        assert!(
            x.shared_dominant >= 1,
            "mode {} at {}: {:?} vs {:?}",
            x.index,
            x.torque_nm,
            x.ours_dominant,
            x.paper_dominant
        );
    }
}

#[test]
fn separation_and_jumps_at_light_load_only() {
    // The paper: at 113 N·m the teeth separate near the top mode with a jump (softening:
    // the upper branch on the way down), no back-side contact; none at 509 or 790 N·m.
    let p = pair();
    for kind in [ModelKind::Nlti, ModelKind::Nltv] {
        let light = separation_sweep(&p, kind, 113.0, control()).expect("solver");
        println!(
            "{kind:?} 113 N·m: separated {:?} (up), {:?} (down); {}",
            light.separated_up, light.separated_down, light.jumps
        );
        assert!(light.max_separated > 0.01, "{kind:?}: no separation at 113 N·m: {}", light.max_separated);
        assert_eq!(light.max_back, 0.0, "{kind:?}: back-side contact at 113 N·m");
        let (lo, hi) = light.jumps.hysteresis_band.expect("up and down branches differ at 113 N·m");
        assert!(light.jumps.up.is_some() && light.jumps.down.is_some(), "{kind:?}: {}", light.jumps);
        assert!(hi - lo >= 20.0, "{kind:?}: hysteresis band {lo}–{hi} Hz");
        for heavy in [509.0, 790.0] {
            let r = separation_sweep(&p, kind, heavy, control()).expect("solver");
            assert_eq!(r.max_separated, 0.0, "{kind:?}: separation at {heavy} N·m");
        }
    }
}
