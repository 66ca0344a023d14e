//! Instantaneous contact ellipse from the relative normal curvatures.
//!
//! Each surface's second fundamental form is taken in one orthonormal basis (e₁, e₂) of
//! the common tangent plane with respect to the common unit normal n (the gear's outward
//! normal, pointing into the pinion): II(w) = −dn·dr, from finite differences of the
//! normals along the surface parameters (Weingarten). Near the contact point the gap
//! between the surfaces along n is ½ wᵀ(II₁ − II₂)w; its eigenvalues k_a ≤ k_b are the
//! relative principal curvatures (Litvin & Fuentes 2004, §9.5 eqs. (9.5.9)–(9.5.13):
//! A = k_a/2, B = k_b/2 there). For an elastic approach δ the ellipse semi-axes are
//! a = √(2δ/k_a) along the first eigenvector and b = √(2δ/k_b) (L&F's 2a = 2√(δ/A)).
//! The 6.35 µm (0.00025 in) approach is the usual convention of unloaded TCA.

use nalgebra::{Matrix2, Matrix3x2, SymmetricEigen};

use super::machine::V3;

/// A surface near a point: (u, v) ↦ (point, unit normal), both in the fixed frame.
pub trait LocalSurface {
    /// Point (m) and unit normal at surface parameters (u, v); None outside the surface.
    fn eval(&self, u: f64, v: f64) -> Option<(V3, V3)>;
}

impl<F: Fn(f64, f64) -> Option<(V3, V3)>> LocalSurface for F {
    fn eval(&self, u: f64, v: f64) -> Option<(V3, V3)> {
        self(u, v)
    }
}

/// Second fundamental form in the basis (e1, e2), w.r.t. the normal `n` (the surface's
/// own normal is flipped to agree with n).
pub fn second_form(
    s: &dyn LocalSurface,
    at: (f64, f64),
    h: (f64, f64),
    basis: (&V3, &V3, &V3),
) -> Option<Matrix2<f64>> {
    let ((u, v), (hu, hv), (n, e1, e2)) = (at, h, basis);
    let flip = |m: V3| if m.dot(n) < 0.0 { -m } else { m };
    let (pu1, nu1) = s.eval(u + hu, v)?;
    let (pu0, nu0) = s.eval(u - hu, v)?;
    let (pv1, nv1) = s.eval(u, v + hv)?;
    let (pv0, nv0) = s.eval(u, v - hv)?;
    let ru = (pu1 - pu0) / (2.0 * hu);
    let rv = (pv1 - pv0) / (2.0 * hv);
    let nu = (flip(nu1) - flip(nu0)) / (2.0 * hu);
    let nv = (flip(nv1) - flip(nv0)) / (2.0 * hv);
    let jm = Matrix3x2::from_columns(&[ru, rv]);
    let g = jm.transpose() * jm;
    let ginv = g.try_inverse()?;
    let mut b = Matrix2::zeros();
    let basis = [e1, e2];
    for i in 0..2 {
        for j in 0..2 {
            // du,dv of the tangent e_j, then dn along it.
            let d = ginv * (jm.transpose() * basis[j]);
            let dn = nu * d[0] + nv * d[1];
            b[(i, j)] = -basis[i].dot(&dn);
        }
    }
    Some(0.5 * (b + b.transpose()))
}

/// The contact ellipse.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Ellipse {
    /// Relative principal curvatures k_a ≤ k_b, 1/m.
    pub curvatures: [f64; 2],
    /// Semi-major and semi-minor axes, m (infinite for a vanishing curvature).
    pub semi_axes: [f64; 2],
    /// Unit direction of the major axis (fixed frame).
    pub major_dir: [f64; 3],
    /// Unit direction of the minor axis (fixed frame).
    pub minor_dir: [f64; 3],
}

/// Ellipse from the two forms (same basis, same normal) and the approach δ.
pub fn ellipse(b1: &Matrix2<f64>, b2: &Matrix2<f64>, e1: &V3, e2: &V3, approach: f64) -> Ellipse {
    let k = b1 - b2;
    let eig = SymmetricEigen::new(k);
    let (ia, ib) = if eig.eigenvalues[0] <= eig.eigenvalues[1] { (0, 1) } else { (1, 0) };
    let ka = eig.eigenvalues[ia];
    let kb = eig.eigenvalues[ib];
    let axis = |k: f64| if k > 0.0 { (2.0 * approach / k).sqrt() } else { f64::INFINITY };
    let va = eig.eigenvectors.column(ia);
    let vb = eig.eigenvectors.column(ib);
    let da = (e1 * va[0] + e2 * va[1]).normalize();
    let db = (e1 * vb[0] + e2 * vb[1]).normalize();
    Ellipse {
        curvatures: [ka, kb],
        semi_axes: [axis(ka), axis(kb)],
        major_dir: [da.x, da.y, da.z],
        minor_dir: [db.x, db.y, db.z],
    }
}

/// An orthonormal tangent basis at normal n.
pub fn tangent_basis(n: &V3) -> (V3, V3) {
    let a = if n.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let e1 = (a - n * a.dot(n)).normalize();
    (e1, n.cross(&e1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_in_a_larger_sphere_gives_the_hertz_axes() {
        // A ball of radius 0.01 inside a socket of radius 0.02 touching at the origin,
        // common normal +z (out of the socket, into the ball): k = 1/0.01 − 1/0.02 = 50.
        let ball = |u: f64, v: f64| {
            let c = V3::new(0.0, 0.0, 0.01);
            let d = V3::new(u, v, -(0.01f64 * 0.01 - u * u - v * v).sqrt());
            Some((c + d, -d.normalize()))
        };
        let socket = |u: f64, v: f64| {
            let c = V3::new(0.0, 0.0, 0.02);
            let d = V3::new(u, v, -(0.02f64 * 0.02 - u * u - v * v).sqrt());
            Some((c + d, -d.normalize()))
        };
        let n = V3::z();
        let (e1, e2) = tangent_basis(&n);
        let b1 = second_form(&ball, (0.0, 0.0), (1e-5, 1e-5), (&n, &e1, &e2)).expect("form");
        let b2 = second_form(&socket, (0.0, 0.0), (1e-5, 1e-5), (&n, &e1, &e2)).expect("form");
        let e = ellipse(&b1, &b2, &e1, &e2, 6.35e-6);
        assert!((e.curvatures[0] - 50.0).abs() < 1e-4 && (e.curvatures[1] - 50.0).abs() < 1e-4, "{e:?}");
        assert!((e.semi_axes[0] - (2.0 * 6.35e-6 / 50.0f64).sqrt()).abs() < 1e-9);
    }
}
