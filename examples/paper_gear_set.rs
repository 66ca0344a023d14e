//! The paper's gear set (Cheng & Lim 2003, Table 1) from the built-in parameters, and its
//! natural frequencies beside Table 2 of the paper.
//!
//! Shows: `hypoid_config::default_params` (params/cheng_lim_2003.yaml, embedded) →
//! `hypoid_model::dynamics::GearPair` → the mean-point mesh geometry and
//! `hypoid_model::modal::{linear_model, modes}` at each torque of Table 2.
//!
//! Run: `cargo run --release --example paper_gear_set`
//!
//! Output (this build):
//!
//! ```text
//! gear set 10×43 teeth, offset 31.75 mm
//! mean radii rm1 40.48 mm, rm2 145.34 mm; pitch angles 16.83°, 72.81°; λ1 26.27 mm, λ2 112.97 mm
//!
//! 113 N·m (km = 3.4325e8 N/m)
//! mode    f [Hz]   Table 2  diff %  dominant
//!    1     206.2     204.1   +1.04  theta_e-theta_2-y2
//!    2     228.2     222.4   +2.62  y2
//!    3     355.5     342.7   +3.74  theta_1-theta_o-y1
//!    4     394.5     391.2   +0.83  theta_o-theta_2
//!    5     427.4     427.4   -0.00  z2-x2
//!    6     438.9     436.6   +0.53  y1-x2-z2
//!    7     791.1     786.0   +0.64  z1-y1-theta_1
//!    8     887.9     887.9   +0.00  x1
//!    9    1450.0    1450.0   -0.00  z1-theta_1-y1
//!
//! 226 N·m (km = 4.9657e8 N/m)
//! mode    f [Hz]   Table 2  diff %  dominant
//!    1     207.3     205.1   +1.08  theta_e-y2-theta_2
//!    2     228.3     222.6   +2.57  y2
//!    3     356.8     344.2   +3.67  theta_1-theta_o-y1
//!    4     394.7     391.3   +0.86  theta_o-theta_2
//!    5     427.4     427.4   -0.00  z2-x2
//!    6     439.0     436.6   +0.56  y1-x2-z2
//!    7     801.2     797.0   +0.53  z1-y1
//!    8     887.9     887.9   +0.00  x1
//!    9    1704.4    1704.4   -0.00  theta_1-z1-y1
//!
//! 509 N·m (km = 5.5936e8 N/m)
//! mode    f [Hz]   Table 2  diff %  dominant
//!    1     207.6     205.2   +1.16  theta_e-y2
//!    2     228.4     222.2   +2.77  y2-theta_e
//!    3     357.2     344.4   +3.71  theta_1-theta_o-y1
//!    4     394.7     391.3   +0.87  theta_o-theta_2
//!    5     427.4     427.4   -0.00  z2-x2
//!    6     439.1     436.5   +0.59  y1-x2-z2
//!    7     803.6     799.7   +0.48  z1-y1
//!    8     887.9     887.9   +0.00  x1
//!    9    1799.1    1799.1   -0.00  theta_1-z1-y1
//! ```

use hypoid_analysis::table2::{PAPER, TORQUES};
use hypoid_model::dynamics::GearPair;
use hypoid_model::modal::{linear_model, modes};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = hypoid_config::default_params()?;
    let pair = GearPair::new(&params)?;
    let g = &pair.mesh.geometry;
    let b = &params.blank;
    println!("gear set {}×{} teeth, offset {:.2} mm", b.pinion_teeth, b.gear_teeth, b.pinion_offset * 1e3);
    println!(
        "mean radii rm1 {:.2} mm, rm2 {:.2} mm; pitch angles {:.2}°, {:.2}°; λ1 {:.2} mm, λ2 {:.2} mm",
        g.mean_radii.0 * 1e3,
        g.mean_radii.1 * 1e3,
        g.pitch_angles.0.to_degrees(),
        g.pitch_angles.1.to_degrees(),
        g.lambda1() * 1e3,
        g.lambda2() * 1e3
    );
    for (col, &torque) in TORQUES.iter().enumerate() {
        let mesh = pair.mesh.at_torque(torque);
        println!("\n{torque} N·m (km = {:.4e} N/m)", mesh.km);
        println!("{:>4} {:>9} {:>9} {:>7}  dominant", "mode", "f [Hz]", "Table 2", "diff %");
        for m in modes(&linear_model(&pair, &mesh)) {
            let paper = PAPER[m.index - 1].frequency_hz[col];
            println!(
                "{:>4} {:>9.1} {:>9.1} {:>+7.2}  {}",
                m.index,
                m.frequency_hz,
                paper,
                100.0 * (m.frequency_hz - paper) / paper,
                m.dominant.join("-")
            );
        }
    }
    Ok(())
}
