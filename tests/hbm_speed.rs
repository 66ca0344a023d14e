//! The shortcuts that make the harmonic balance curve fast (issue 14, "Speed"): the
//! monodromy at a subset of the points, and the reuse of factorisations by the
//! continuation. Each is checked against doing the full work.

use hypoid_config as config;
use hypoid_hbm::gear::{CurveSettings, GearHbm, DEFAULT_STABILITY_STRIDE};
use hypoid_model::dynamics::{GearPair, ModelKind};

fn pair() -> GearPair {
    let map = config::default_map();
    GearPair::new(&config::model_params(&map).expect("params")).expect("geometry")
}

/// The stability flag of every point of the 100–2000 Hz curve, with the monodromy at
/// every `DEFAULT_STABILITY_STRIDE`-th point (plus folds, grazings and bisection:
/// `GearHbm::sparse_stability`), equals the flag from the monodromy at every point;
/// so do the stability changes. NLTI and NLTV, 113 N·m (separating, both folds, an
/// unstable branch) and 509 N·m (in contact).
#[test]
fn sparse_stability_equals_full() {
    let pair = pair();
    for kind in [ModelKind::Nlti, ModelKind::Nltv] {
        for torque in [113.0, 509.0] {
            let g = GearHbm::new(&pair, kind, torque).expect("hbm");
            let full = g.curve(&CurveSettings { stability_stride: 1, ..Default::default() }).expect("full");
            let sparse = g.curve(&CurveSettings::default()).expect("sparse");
            assert_eq!(full.points.len(), sparse.points.len(), "the same continuation");
            let computed = sparse.floquet.iter().filter(|f| f.is_some()).count();
            let mismatches = full.points.iter().zip(&sparse.points).filter(|(a, b)| a.stable != b.stable).count();
            let unstable = full.points.iter().filter(|p| !p.stable).count();
            eprintln!(
                "{} {torque} N·m: {} points, {unstable} unstable; monodromy at {computed} (stride {}); {mismatches} flags differ",
                kind.name(),
                full.points.len(),
                DEFAULT_STABILITY_STRIDE
            );
            assert_eq!(mismatches, 0);
            assert!(computed < full.points.len(), "fewer monodromies than points");
            let ch = |c: &hypoid_hbm::gear::Curve| {
                c.stability_changes.iter().map(|x| (x.kind, x.from_hz, x.to_hz)).collect::<Vec<_>>()
            };
            assert_eq!(ch(&full), ch(&sparse), "the same stability changes");
            if torque == 113.0 {
                assert!(unstable > 0, "the unstable branch is on the curve");
            }
        }
    }
}

/// The NLTV curve at 113 N·m reuses its factorisations: fewer LU factorisations than
/// points (the plain corrector made about four per point).
#[test]
fn nltv_curve_reuses_factorisations() {
    let pair = pair();
    let g = GearHbm::new(&pair, ModelKind::Nltv, 113.0).expect("hbm");
    let c = g.curve(&CurveSettings { stability: false, ..Default::default() }).expect("curve");
    eprintln!("nltv 113 N·m: {} points, {} factorisations", c.points.len(), c.branch.factorisations);
    assert!(c.branch.factorisations < c.points.len() / 2, "{} factorisations", c.branch.factorisations);
    assert_eq!(c.folds.len(), 2, "both folds");
}
