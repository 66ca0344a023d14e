//! The command line as a user runs it: output formats, exit codes, bad input.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir.join(name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A params file holding `body` under `/**: ros__parameters:`.
fn params_file(name: &str, body: &str) -> PathBuf {
    let p = tmp(name);
    let indented: String = body.lines().map(|l| format!("    {l}\n")).collect();
    std::fs::write(&p, format!("/**:\n  ros__parameters:\n{indented}")).expect("write params");
    p
}

fn run_modes_with(name: &str, body: &str) -> Output {
    let p = params_file(name, body);
    bin().args(["modes", "--params"]).arg(&p).output().expect("run")
}

fn assert_param_error(o: &Output, key: &str, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "exit code; stderr: {}", stderr(o));
    let e = stderr(o);
    assert!(e.contains(key) && e.contains(needle), "message should name `{key}` and say `{needle}`: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn modes_json_is_one_document_sorted_without_rigid_mode() {
    let o = bin().args(["modes", "--json", "--torque", "113,226,509"]).output().expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let torques = v["torques"].as_array().expect("torques");
    assert_eq!(torques.len(), 3);
    for t in torques {
        let modes = t["modes"].as_array().expect("modes");
        assert_eq!(modes.len(), 9);
        let f: Vec<f64> = modes.iter().map(|m| m["frequency_hz"].as_f64().expect("f")).collect();
        assert!(f.windows(2).all(|w| w[0] <= w[1]) && f[0] > 100.0, "{f:?}");
        for m in modes {
            let z = m["damping_ratio"].as_f64().expect("zeta");
            assert!(z > 0.0 && z < 1.0);
            assert!(m["error_percent"].as_f64().expect("err").abs() < 5.0);
            assert!(!m["dominant"].as_array().expect("dominant").is_empty());
        }
    }
    assert_eq!(torques[0]["torque_nm"].as_f64(), Some(113.0));
}

#[test]
fn simulate_writes_csv_with_units_and_mean_force_w0() {
    let out = tmp("run.csv");
    let o = bin()
        .args(["simulate", "--torque", "226", "--speed-rpm", "3000", "--duration", "0.2", "--out"])
        .arg(&out)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).expect("csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("time [s],mesh_force [N],static_force [N],stiffness [N/m],dynamic_te [m]"), "{header}");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().expect("number")).collect()).collect();
    assert_eq!(rows.len(), 5121, "25.6 kHz × 0.2 s + the sample at t = 0");
    let tail = &rows[rows.len() / 2..];
    let mean = tail.iter().map(|r| r[1]).sum::<f64>() / tail.len() as f64;
    let w0 = rows[0][2];
    assert!((mean - w0).abs() < 0.01 * w0, "mean {mean} vs W0 {w0}");
    // Samples are on the grid, contiguous.
    for w in rows.windows(2) {
        assert!((w[1][0] - w[0][0] - 1.0 / 25600.0).abs() < 1e-8);
    }
}

#[test]
fn bad_params_name_the_key_and_exit_2() {
    assert_param_error(
        &run_modes_with("zero_mass.yaml", "system:\n  pinion_mass: 0.0"),
        "system.pinion_mass",
        "must be > 0",
    );
    assert_param_error(
        &run_modes_with("neg_stiff.yaml", "system:\n  axial_support_stiffness: -1.0e8"),
        "system.axial_support_stiffness",
        "must be > 0",
    );
    assert_param_error(&run_modes_with("nan.yaml", "system:\n  gear_inertia: .nan"), "system.gear_inertia", "finite");
    assert_param_error(
        &run_modes_with("type.yaml", "system:\n  gear_mass: heavy"),
        "system.gear_mass",
        "expected a number, found string",
    );
    assert_param_error(&run_modes_with("ratio.yaml", "damping:\n  mesh: 1.0"), "damping.mesh", "must be < 1");
    assert_param_error(
        &run_modes_with(
            "empty_lte.yaml",
            "mesh:\n  levels:\n    t100:\n      torque: 100.0\n      stiffness: 3.0e8\n      lte_mean: 0.0\n      lte_cos: []\n      lte_sin: []",
        ),
        "mesh.levels.t100.lte_cos",
        "empty LTE series",
    );
    assert_param_error(
        &run_modes_with("missing.yaml", "mesh:\n  levels:\n    t100:\n      torque: 100.0\n      lte_mean: 0.0\n      lte_cos: [1.0e-6]\n      lte_sin: [0.0]"),
        "mesh.levels.t100.stiffness",
        "missing",
    );
    assert_param_error(&run_modes_with("unknown.yaml", "system:\n  pinion_mas: 12.0"), "system.pinion_mas", "unknown");
    // A mesh table file with a bad value: the params error names the key, the file, the
    // line and the column.
    let good = bin().args(["mesh-tables", "--out"]).arg(tmp("good_mesh.csv")).output().expect("run");
    assert!(good.status.success(), "{}", stderr(&good));
    let text = std::fs::read_to_string(tmp("good_mesh.csv")).expect("read");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header = lines.iter().position(|l| l.starts_with("flank,")).expect("header");
    let mut cells: Vec<String> = lines[header + 3].split(',').map(String::from).collect();
    cells[27] = "-4e8".into(); // km
    lines[header + 3] = cells.join(",");
    let bad = tmp("bad_mesh.csv");
    std::fs::write(&bad, lines.join("\n")).expect("write");
    let o = run_modes_with("tables.yaml", &format!("mesh:\n  tables: {}", bad.display()));
    assert_param_error(&o, "mesh.tables", &format!("bad_mesh.csv: line {}, column km", header + 4));
    let o = run_modes_with("no_tables.yaml", "mesh:\n  tables: /nonexistent/mesh.csv");
    assert_param_error(&o, "mesh.tables", "cannot read");
    // The written default tables load back as a user's file, and check passes.
    let o = bin().args(["mesh-tables", "--json", "--check"]).arg(tmp("good_mesh.csv")).output().expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bin().args(["mesh-tables", "--check"]).arg(&bad).output().expect("run");
    assert_eq!(o.status.code(), Some(1), "a bad table file fails the check: {}", stderr(&o));
    let broken = tmp("broken.yaml");
    std::fs::write(&broken, "/**:\n  ros__parameters:\n    system: [unclosed\n").expect("write");
    let o = bin().args(["modes", "--params"]).arg(&broken).output().expect("run");
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("broken.yaml"), "{}", stderr(&o));
}

#[test]
fn bad_arguments_exit_2_without_panic() {
    for args in [
        vec!["simulate", "--torque", "inf", "--speed", "100", "--duration", "0.01"],
        vec!["simulate", "--torque", "nan", "--speed", "100", "--duration", "0.01"],
        vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "0"],
        vec!["modes", "--torque", "abc"],
        vec!["modes", "--params", "/nonexistent/params.yaml"],
        vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "0.01", "--model", "quantum"],
    ] {
        let o = bin().args(&args).output().expect("run");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
}

/// (header width, every row's width, rows) of a CSV file as Python's csv module reads it
/// (RFC 4180 quoting); `#` comment lines skipped.
fn csv_widths(path: &std::path::Path) -> (usize, Vec<usize>) {
    let script = "import csv, json, sys\n\
                  rows = [r for r in csv.reader(l for l in open(sys.argv[1], newline='') if not l.startswith('#'))]\n\
                  print(json.dumps([len(r) for r in rows]))";
    let o = Command::new("python3").arg("-c").arg(script).arg(path).output().expect("python3 is needed for this test");
    assert!(o.status.success(), "python3 csv: {}", stderr(&o));
    let w: Vec<usize> = serde_json::from_slice(&o.stdout).expect("widths");
    assert!(w.len() > 1, "{}: no rows", path.display());
    (w[0], w[1..].to_vec())
}

#[test]
fn every_csv_output_reads_with_a_csv_reader() {
    let sim = tmp("reader.csv");
    let o = bin()
        .args(["simulate", "--torque", "113", "--speed", "880", "--duration", "0.02", "--out"])
        .arg(&sim)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = csv_widths(&sim);
    assert_eq!(header, 14, "simulate header fields");
    assert!(rows.iter().all(|&w| w == header), "row widths {:?}", rows.iter().find(|&&w| w != header));
    assert_eq!(rows.len(), 513, "25.6 kHz × 0.02 s + the sample at t = 0");
    let text = std::fs::read_to_string(&sim).expect("csv");
    assert!(text.lines().next().is_some_and(|h| h.contains(",contact [-],mesh_phase [rad]")), "{text:.300}");
    // The other CSV writers.
    let dir = tmp("reader_out");
    let runs: [(&[&str], &str); 3] = [
        (
            &["sweep", "--torque", "113", "--from", "1000", "--to", "1020", "--step", "10", "--quiet", "--out"],
            "sweep.csv",
        ),
        (&["spectrum", "--torque", "226", "--mesh-hz", "580", "--cycles", "8", "--out"], "spectrum.csv"),
        (
            &[
                "waterfall",
                "--torque",
                "509",
                "--from-rpm",
                "3000",
                "--to-rpm",
                "3100",
                "--steps",
                "2",
                "--quiet",
                "--out",
            ],
            "waterfall.csv",
        ),
    ];
    for (args, file) in runs {
        let o = bin().args(args).arg(&dir).output().expect("run");
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let (header, rows) = csv_widths(&dir.join(file));
        assert!(header > 2 && rows.iter().all(|&w| w == header), "{file}: header {header}, rows {rows:?}");
    }
    let tables = tmp("reader_tables.csv");
    let o = bin().args(["mesh-tables", "--out"]).arg(&tables).output().expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = csv_widths(&tables);
    assert!(header == 30 && rows.iter().all(|&w| w == header), "mesh tables: header {header}");
}
