//! Table 2 of the paper — natural frequencies of the linear time-invariant model at
//! three torques — and the comparison of ours against it.

use hypoid_model::dynamics::GearPair;
use hypoid_model::modal::{linear_model, modes, Mode};

/// Torques of Table 2, N·m.
pub const TORQUES: [f64; 3] = [113.0, 226.0, 509.0];

/// One row of Table 2 (modes in order of frequency).
pub struct PaperMode {
    pub index: usize,
    pub family: &'static str,
    /// Primary modal coordinates as printed, in our coordinate names.
    pub dominant: &'static [&'static str],
    /// Natural frequency at 113, 226, 509 N·m, Hz.
    pub frequency_hz: [f64; 3],
}

pub const PAPER: [PaperMode; 9] = [
    PaperMode {
        index: 1,
        family: "out-of-phase torsion and translation",
        dominant: &["y1", "y2", "theta_e"],
        frequency_hz: [204.1, 205.1, 205.2],
    },
    PaperMode {
        index: 2,
        family: "in-phase torsion and translation",
        dominant: &["y1", "y2", "theta_e"],
        frequency_hz: [222.4, 222.6, 222.2],
    },
    PaperMode {
        index: 3,
        family: "out-of-phase torsion and translation",
        dominant: &["y1", "x2", "z2", "theta_e", "theta_o"],
        frequency_hz: [342.7, 344.2, 344.4],
    },
    PaperMode {
        index: 4,
        family: "out-of-phase torsion and translation",
        dominant: &["y1", "x2", "z2", "theta_o"],
        frequency_hz: [391.2, 391.3, 391.3],
    },
    PaperMode { index: 5, family: "pure translation", dominant: &["z2"], frequency_hz: [427.4, 427.4, 427.4] },
    PaperMode {
        index: 6,
        family: "out-of-phase torsion and translation",
        dominant: &["y1", "x2", "z2", "theta_o"],
        frequency_hz: [436.6, 436.6, 436.5],
    },
    PaperMode {
        index: 7,
        family: "out-of-phase torsion and translation",
        dominant: &["z1", "y1", "x2", "z2"],
        frequency_hz: [786.0, 797.0, 799.7],
    },
    PaperMode { index: 8, family: "pure translation", dominant: &["x1"], frequency_hz: [887.9, 887.9, 887.9] },
    PaperMode {
        index: 9,
        family: "out-of-phase torsion and translation",
        dominant: &["z1", "y1"],
        frequency_hz: [1450.0, 1704.4, 1799.1],
    },
];

/// Our modes at a torque (from the torque levels' km).
pub fn modes_at(pair: &GearPair, torque: f64) -> Vec<Mode> {
    modes(&linear_model(pair, &pair.mesh.at_torque(torque)))
}

/// One compared entry.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Compared {
    pub torque_nm: f64,
    pub index: usize,
    pub ours_hz: f64,
    pub paper_hz: f64,
    pub error_percent: f64,
    pub ours_dominant: Vec<String>,
    pub paper_dominant: Vec<String>,
    /// Paper's primary coordinates that are among ours.
    pub shared_dominant: usize,
}

/// All 27 comparisons (9 modes × 3 torques).
pub fn compare(pair: &GearPair) -> Vec<Compared> {
    let mut out = vec![];
    for (ti, &t) in TORQUES.iter().enumerate() {
        let ours = modes_at(pair, t);
        for (p, o) in PAPER.iter().zip(&ours) {
            let paper = p.frequency_hz[ti];
            out.push(Compared {
                torque_nm: t,
                index: p.index,
                ours_hz: o.frequency_hz,
                paper_hz: paper,
                error_percent: 100.0 * (o.frequency_hz - paper) / paper,
                ours_dominant: o.dominant.clone(),
                paper_dominant: p.dominant.iter().map(|s| s.to_string()).collect(),
                shared_dominant: p.dominant.iter().filter(|d| o.dominant.iter().any(|x| x == *d)).count(),
            });
        }
    }
    out
}
