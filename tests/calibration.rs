//! The fitted values in params/cheng_lim_2003.yaml are what `calibrate` gives.

use hypoid_analysis::calibration::calibrate;
use hypoid_config as config;

#[test]
fn default_params_carry_the_calibration() {
    let p = config::default_params().expect("default params");
    let c = calibrate(&p).expect("reachable");
    let close = |a: f64, b: f64| (a - b).abs() <= 2e-4 * b.abs();
    assert!(
        close(p.system.pinion_bending_lever, c.pinion_bending_lever),
        "{} {}",
        p.system.pinion_bending_lever,
        c.pinion_bending_lever
    );
    assert!(close(p.system.gear_bending_lever, c.gear_bending_lever));
    for (t, k) in c.stiffness {
        let level = p.mesh.levels.iter().find(|l| l.torque == t).expect("level");
        assert!(close(level.stiffness, k), "{t} N·m: params {} vs fitted {k}", level.stiffness);
    }
}
