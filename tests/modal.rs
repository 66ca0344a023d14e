//! The reduced (relative-coordinate) equations of the rotor model against its modal
//! analysis, on the built-in parameters.

use hypoid_model::dynamics::{GearPair, ModelKind, PhaseSegment, State, STATES};
use hypoid_model::integrator::HybridOde;
use hypoid_model::modal::{linear_model, modes};
use nalgebra::DMatrix;

#[test]
fn reduced_equations_have_the_same_spectrum() {
    // Undamped: the 9-DOF relative-coordinate state matrix must have eigenvalues ±iω
    // with the ω of the 10-DOF absolute model (rigid-body mode removed).
    let mut p = hypoid_config::default_params().unwrap();
    p.damping.mesh = 0.0;
    p.damping.support = 0.0;
    p.damping.shaft = 0.0;
    let pair = GearPair::new(&p).unwrap();
    for torque in [113.0, 509.0] {
        let mesh = pair.mesh.with(torque, pair.mesh.at_torque(torque).km, hypoid_model::lte::Lte::single(0.0));
        let ode = pair.ode(ModelKind::Lti, mesh, PhaseSegment::constant(0.0, 0.0, 100.0));
        let y0 = ode.equilibrium(0.0);
        let f0 = ode.rhs(0.0, &y0, hypoid_model::backlash::Contact::DriveSide);
        let a = DMatrix::<f64>::from_fn(STATES, STATES, |i, j| {
            let mut y = y0;
            y[j] += 1e-6;
            let f: State = ode.rhs(0.0, &y, hypoid_model::backlash::Contact::DriveSide);
            (f[i] - f0[i]) / 1e-6
        });
        let mut w: Vec<f64> =
            a.complex_eigenvalues().iter().filter(|e| e.im > 0.0).map(|e| e.im / std::f64::consts::TAU).collect();
        w.sort_by(f64::total_cmp);
        let lm = linear_model(&pair, &mesh);
        let m = modes(&lm);
        assert_eq!(w.len(), 9, "{w:?}");
        for (fr, md) in w.iter().zip(&m) {
            assert!((fr - md.frequency_hz).abs() < 1e-6 * md.frequency_hz, "{fr} vs {}", md.frequency_hz);
        }
    }
}
