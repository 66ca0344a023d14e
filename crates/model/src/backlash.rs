//! The three-branch mesh force law with backlash: the paper's eqs. (9)–(10), made
//! self-consistent, with a separate flank for back-side contact.
//!
//! Eq. (9) as printed adds W0 and b_c in its back-side branch in a way that does not give
//! a negative (back-flank) force, and its middle branch is stated in δd alone. The law
//! used here is written in two deflections:
//! - drive flank: s = δd − eL + W0/km (m), with rate ṡ = δ̇d − ėL, so that the drive-side
//!   force km·s + cm·ṡ equals eq. (9)'s W0 + km(δd − eL) + cm(δ̇d − ėL) exactly (W0/km is
//!   the static deflection, δd − s = eL − W0/km the unloaded, kinematic position ε0 of
//!   §3). km may vary with the mesh phase: eq. (9) multiplies the instantaneous km(t).
//! - coast flank: s_b (m), its penetration past the point where the coast flanks touch,
//!   which is a backlash b_c behind the unloaded drive contact (see `dynamics` for how
//!   s_b is measured along the coast flank's own line of action). With the coast flank
//!   the mirror image of the drive flank, s_b = −(s + b_c).
//!
//! Then:
//! - DRIVE_SIDE: s > 0 and Wd = km·s + cm·ṡ > 0 (eq. (10)'s Wd > 0): force Wd on the
//!   drive flank;
//! - BACK_SIDE: s_b > 0 and Wb = kc·s_b + cm·ṡ_b > 0: force Wb on the coast flank;
//! - SEPARATED otherwise: force 0.
//!
//! Contact therefore never pulls (the paper's "Wd = 0" branch covers both a geometric gap
//! and damping-driven lift-off), and re-contact happens where s (or s_b) crosses 0. The
//! guards below are positive exactly inside each branch, which is what the event
//! location of the integrator needs.

/// Contact state of the mesh. The discriminants are the wire values of
/// `hypoid_msgs/MeshForce.contact`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[repr(u8)]
pub enum Contact {
    /// The drive flanks carry the load (s > 0, Wd > 0).
    DriveSide = 0,
    /// The teeth are apart: no mesh force.
    Separated = 1,
    /// The coast flanks are in contact (back-side impact, s_b > 0, Wb > 0).
    BackSide = 2,
}

/// Mesh stiffness and damping of both flanks at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshLaw {
    /// km of the drive flank, N/m.
    pub km: f64,
    /// Stiffness of the coast flank, N/m.
    pub kc: f64,
    /// cm, N·s/m.
    pub cm: f64,
}

/// Deflections of both flanks (m) and their rates (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Deflection {
    /// Drive flank s.
    pub s: f64,
    /// ṡ.
    pub sd: f64,
    /// Coast flank s_b.
    pub sb: f64,
    /// ṡ_b.
    pub sbd: f64,
}

impl Deflection {
    /// The coast deflection of a mirror-image coast flank behind a backlash b_c (m).
    pub fn mirrored(s: f64, sd: f64, backlash: f64) -> Deflection {
        Deflection { s, sd, sb: -(s + backlash), sbd: -sd }
    }
}

impl MeshLaw {
    /// Force magnitude (N, ≥ 0 inside its branch) on the flank engaged in state `c`.
    #[inline]
    pub fn force(&self, c: Contact, d: &Deflection) -> f64 {
        match c {
            Contact::DriveSide => self.km * d.s + self.cm * d.sd,
            Contact::Separated => 0.0,
            Contact::BackSide => self.kc * d.sb + self.cm * d.sbd,
        }
    }

    /// Guard of state `c`, in metres: positive exactly while `c` holds.
    #[inline]
    pub fn guard(&self, c: Contact, d: &Deflection) -> f64 {
        match c {
            Contact::DriveSide => self.drive_guard(d),
            Contact::BackSide => self.back_guard(d),
            Contact::Separated => (-self.drive_guard(d)).min(-self.back_guard(d)),
        }
    }

    #[inline]
    fn drive_guard(&self, d: &Deflection) -> f64 {
        d.s.min(d.s + self.cm * d.sd / self.km)
    }

    #[inline]
    fn back_guard(&self, d: &Deflection) -> f64 {
        d.sb.min(d.sb + self.cm * d.sbd / self.kc)
    }

    /// The contact state of a deflection.
    #[inline]
    pub fn classify(&self, d: &Deflection) -> Contact {
        if self.drive_guard(d) > 0.0 {
            Contact::DriveSide
        } else if self.back_guard(d) > 0.0 {
            Contact::BackSide
        } else {
            Contact::Separated
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: MeshLaw = MeshLaw { km: 4e8, kc: 4e8, cm: 2e3 };
    const B: f64 = 1e-4;

    #[test]
    fn branches_and_guards_agree() {
        for &(s, sd) in &[(1e-5, 0.0), (1e-5, -10.0), (-1e-5, 0.0), (-2e-4, 0.0), (-2e-4, 50.0), (1e-9, 1.0)] {
            let d = Deflection::mirrored(s, sd, B);
            let c = LAW.classify(&d);
            let f = LAW.force(c, &d);
            match c {
                Contact::DriveSide | Contact::BackSide => assert!(f > 0.0),
                Contact::Separated => assert_eq!(f, 0.0),
            }
            for other in [Contact::DriveSide, Contact::Separated, Contact::BackSide] {
                assert_eq!(LAW.guard(other, &d) > 0.0, other == c, "{s} {sd} {other:?}");
            }
        }
        // Back side only past the backlash.
        assert_eq!(LAW.classify(&Deflection::mirrored(-0.5 * B, 0.0, B)), Contact::Separated);
        assert_eq!(LAW.classify(&Deflection::mirrored(-1.5 * B, 0.0, B)), Contact::BackSide);
        // Lift-off by damping: s > 0 but the force would pull.
        assert_eq!(LAW.classify(&Deflection::mirrored(1e-6, -1.0, B)), Contact::Separated);
        // Drive-side branch equals eq. (9)'s W0 + km(δd − eL) + cm(δ̇d − ėL).
        let (w0, dd_el, rate) = (5000.0, 3e-6, 0.01);
        let d = Deflection::mirrored(dd_el + w0 / LAW.km, rate, B);
        assert!((LAW.force(Contact::DriveSide, &d) - (w0 + LAW.km * dd_el + LAW.cm * rate)).abs() < 1e-9);
        // A softer coast flank gives a smaller back-side force for the same penetration.
        let soft = MeshLaw { kc: 2e8, ..LAW };
        let d = Deflection::mirrored(-2e-4, 0.0, B);
        assert!((soft.force(Contact::BackSide, &d) - 0.5 * LAW.force(Contact::BackSide, &d)).abs() < 1e-9);
    }
}
