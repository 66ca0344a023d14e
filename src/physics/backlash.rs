//! The three-branch mesh force law with backlash: the paper's eq. (9)–(10), made
//! self-consistent.
//!
//! Eq. (9) as printed adds W0 and b_c in its back-side branch in a way that does not give
//! a negative (back-flank) force, and its middle branch is stated in δd alone. The law
//! used here is written in the mesh deflection
//!   s = δd − eL + W0/km   (m),
//! so that the drive-side branch km·s + cm·ṡ equals eq. (9)'s W0 + km(δd − eL) +
//! cm(δ̇d − ėL) exactly (W0/km is the static deflection; ṡ = δ̇d − ėL while km and W0 are
//! constant). Then:
//! - DRIVE_SIDE: s > 0 and Wd = km·s + cm·ṡ > 0 (eq. (10)'s Wd > 0): force Wd;
//! - BACK_SIDE: s < −b_c and km·(s + b_c) + cm·ṡ < 0: force km·(s + b_c) + cm·ṡ (< 0);
//! - SEPARATED otherwise: force 0.
//!
//! Contact therefore never pulls (the paper's "Wd = 0" branch covers both a geometric gap
//! and damping-driven lift-off), and re-contact happens where s crosses 0 (or −b_c). The
//! guards below are positive exactly inside each branch, which is what the event
//! location of the integrator needs.

/// Contact state of the mesh. The discriminants are the wire values of
/// `hypoid_msgs/MeshForce.contact`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[repr(u8)]
pub enum Contact {
    DriveSide = 0,
    Separated = 1,
    BackSide = 2,
}

impl Contact {
    pub fn name(self) -> &'static str {
        match self {
            Contact::DriveSide => "DRIVE_SIDE",
            Contact::Separated => "SEPARATED",
            Contact::BackSide => "BACK_SIDE",
        }
    }
}

/// Mesh stiffness, damping and backlash at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshLaw {
    /// km, N/m.
    pub km: f64,
    /// cm, N·s/m.
    pub cm: f64,
    /// b_c, m (total backlash along the line of action).
    pub backlash: f64,
}

impl MeshLaw {
    /// Mesh force (N) in contact state `c` for deflection s (m) and its rate ṡ (m/s).
    #[inline]
    pub fn force(&self, c: Contact, s: f64, sd: f64) -> f64 {
        match c {
            Contact::DriveSide => self.km * s + self.cm * sd,
            Contact::Separated => 0.0,
            Contact::BackSide => self.km * (s + self.backlash) + self.cm * sd,
        }
    }

    /// Guard of state `c`, in metres: positive exactly while `c` holds.
    #[inline]
    pub fn guard(&self, c: Contact, s: f64, sd: f64) -> f64 {
        let drive = s.min(s + self.cm * sd / self.km);
        let back = (-(s + self.backlash)).min(-(s + self.backlash) - self.cm * sd / self.km);
        match c {
            Contact::DriveSide => drive,
            Contact::BackSide => back,
            Contact::Separated => (-drive).min(-back),
        }
    }

    /// The contact state of deflection s and rate ṡ.
    #[inline]
    pub fn classify(&self, s: f64, sd: f64) -> Contact {
        if self.guard(Contact::DriveSide, s, sd) > 0.0 {
            Contact::DriveSide
        } else if self.guard(Contact::BackSide, s, sd) > 0.0 {
            Contact::BackSide
        } else {
            Contact::Separated
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: MeshLaw = MeshLaw { km: 4e8, cm: 2e3, backlash: 1e-4 };

    #[test]
    fn branches_and_guards_agree() {
        for &(s, sd) in &[(1e-5, 0.0), (1e-5, -10.0), (-1e-5, 0.0), (-2e-4, 0.0), (-2e-4, 50.0), (1e-9, 1.0)] {
            let c = LAW.classify(s, sd);
            let f = LAW.force(c, s, sd);
            match c {
                Contact::DriveSide => assert!(f > 0.0),
                Contact::BackSide => assert!(f < 0.0),
                Contact::Separated => assert_eq!(f, 0.0),
            }
            for other in [Contact::DriveSide, Contact::Separated, Contact::BackSide] {
                assert_eq!(LAW.guard(other, s, sd) > 0.0, other == c, "{s} {sd} {other:?}");
            }
        }
        // Lift-off by damping: s > 0 but the force would pull.
        assert_eq!(LAW.classify(1e-6, -1.0), Contact::Separated);
        // Drive-side branch equals eq. (9)'s W0 + km(δd − eL) + cm(δ̇d − ėL).
        let (w0, dd_el, rate) = (5000.0, 3e-6, 0.01);
        let s = dd_el + w0 / LAW.km;
        assert!((LAW.force(Contact::DriveSide, s, rate) - (w0 + LAW.km * dd_el + LAW.cm * rate)).abs() < 1e-9);
    }
}
