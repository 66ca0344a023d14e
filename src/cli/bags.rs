//! `info`, `resim`, `recover`, `replay`: the recording tools. Each takes a bag directory
//! (rosbag2 layout) or a single `.mcap` file, and streams it: memory stays bounded by a
//! chunk whatever the bag's size.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use super::limits;
use super::{CliError, CliResult, ParamsArg};
use hypoid_bag::bag::{BagError, BagWriter};
use hypoid_bag::bag_stream::{scan_file, Event, ScanOptions};
use hypoid_bag::metadata_yaml::{self, BagStats, FileStats};
use hypoid_bag::{bag_dir, bag_info};
use hypoid_messages::topics::{Qos, TopicSpec};
use hypoid_node::node_params::{Compression, NodeParams};
use hypoid_node::resim;

fn bag_err(e: BagError) -> CliError {
    CliError::runtime(e)
}

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// A bag directory (metadata.yaml and .mcap files) or a single .mcap file.
    bag: PathBuf,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// `--out` of the tools that write a recording.
const BAG_OUT: [(&str, &str); 1] = [("mcap", "an MCAP recording")];

pub fn info(a: InfoArgs) -> CliResult {
    let i = match bag_info::info(&a.bag) {
        Ok(i) => i,
        Err(BagError::Corrupt { path, detail, .. }) => return Err(damaged(&a.bag, &path, &detail)),
        Err(e) => return Err(bag_err(e)),
    };
    if a.json {
        println!("{}", serde_json::to_string(&i).map_err(CliError::runtime)?);
        return Ok(());
    }
    let fmt_t = |ns: u64| {
        humantime::format_rfc3339_nanos(std::time::UNIX_EPOCH + std::time::Duration::from_nanos(ns)).to_string()
    };
    if i.files.is_empty() {
        println!("Files:             {}", i.path);
    } else {
        println!("Bag directory:     {}", i.path);
        for (k, f) in i.files.iter().enumerate() {
            println!(
                "{}{} ({:.3} MiB, {} messages, {:.3} s)",
                if k == 0 { "Files:             " } else { "                   " },
                f.path,
                f.bytes as f64 / 1048576.0,
                f.messages,
                f.duration_s
            );
        }
        println!("metadata.yaml:     {}", i.metadata_yaml.as_deref().unwrap_or("missing"));
    }
    println!("Bag size:          {:.3} MiB", i.bytes as f64 / 1048576.0);
    println!("Storage id:        mcap (profile {})", i.profile);
    println!("Duration:          {:.6} s", i.duration_s);
    println!("Start:             {}", fmt_t(i.start_ns));
    println!("End:               {}", fmt_t(i.end_ns));
    println!("Messages:          {}", i.messages);
    println!(
        "Chunks:            {} ({})",
        i.chunks,
        if i.compression.is_empty() { "none".into() } else { i.compression.join(", ") }
    );
    println!("Read from:         {} ({} bytes read)", i.method, i.bytes_read);
    println!("Topic information:");
    for (t, ty, n, enc) in &i.topics {
        println!("  Topic: {t} | Type: {ty} | Count: {n} | Serialization Format: {enc}");
    }
    Ok(())
}

/// A recording (`file`, in the bag `bag`) that cannot be read strictly: how much of it
/// `recover` gets back, counted by a lenient scan.
fn damaged(bag: &Path, file: &Path, detail: &str) -> CliError {
    let opts = ScanOptions { strict: false, messages: true };
    let readable = match scan_file(file, opts, |_| ControlFlow::Continue(())) {
        Ok(e) if e.messages > 0 => format!(
            "{} messages are readable up to the damage: `hypoid_dynamics recover {} --out {}` copies them \
             into a complete {}",
            e.messages,
            bag.display(),
            if bag.is_dir() { "FIXED_DIR" } else { "FIXED.mcap" },
            if bag.is_dir() { "bag with a rebuilt metadata.yaml" } else { "file" }
        ),
        // A bag directory cut right after a split: this file holds nothing readable, but
        // recover still makes a complete bag of the others (and a rebuilt metadata.yaml).
        _ if bag.is_dir() => format!(
            "no message of this file is readable before the damage: `hypoid_dynamics recover {} --out FIXED_DIR` \
             copies the bag's other files into a complete bag with a rebuilt metadata.yaml",
            bag.display()
        ),
        _ => "no message is readable before the damage (nothing to recover)".to_string(),
    };
    CliError::runtime(format!("{}: truncated or corrupt ({detail}); {readable}", file.display()))
}

#[derive(clap::Args, Debug)]
pub struct ResimArgs {
    /// Recording (a bag directory or a .mcap file) whose command topics drive the model.
    bag: PathBuf,
    /// Output MCAP file.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    params: ParamsArg,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn resim(a: ResimArgs) -> CliResult {
    limits::out_extension("--out", &a.out, &BAG_OUT)?;
    // The recording's own parameters, then --params and -p over them.
    let recorded = resim::recorded_params(&a.bag).map_err(CliError::runtime)?;
    let mut map = hypoid_config::default_map();
    if let Some(r) = &recorded {
        hypoid_config::merge_into(&mut map, r.clone())?;
    }
    if let Some(f) = &a.params.params {
        hypoid_config::merge_into(&mut map, hypoid_config::load_given(f, "hypoid_dynamics")?)?;
    }
    for s in &a.params.set {
        let (k, v) = s
            .split_once(":=")
            .filter(|(k, _)| !k.is_empty())
            .ok_or_else(|| CliError::usage(format!("-p `{s}`: expected NAME:=VALUE, e.g. limits.max_speed:=1500")))?;
        if !map.contains_key(k) {
            return Err(hypoid_config::ConfigError::Unknown { key: k.to_string() }.into());
        }
        let value = hypoid_config::parse_override_value(k, v)?;
        map.insert(k.to_string(), value);
    }
    if recorded.is_none() && a.params.params.is_none() && a.params.set.is_empty() {
        eprintln!("{}: carries no parameters; resimulating with the built-in defaults", a.bag.display());
    }
    let files = bag_dir::files(&a.bag).map_err(bag_err)?;
    let mut inputs = a.params.inputs(&map);
    inputs.extend(files.files.iter().map(|f| ("BAG".to_string(), f.clone())));
    limits::not_an_input("--out", &a.out, &inputs)?;
    not_inside("--out", &a.out, &files)?;
    let p = NodeParams::from_map(&map)?;
    // Only the commands are kept; the outputs stream past.
    let mut commands = resim::Commands::default();
    let mut bad = None;
    for f in &files.files {
        scan_file(f, ScanOptions { strict: true, messages: true }, |e| match e {
            Event::Message { msg, .. } => match commands.add(&msg) {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    bad = Some(format!("{}: {e}", f.display()));
                    ControlFlow::Break(())
                }
            },
            _ => ControlFlow::Continue(()),
        })
        .map_err(bag_err)?;
        if let Some(e) = bad.take() {
            return Err(CliError::runtime(e));
        }
    }
    let (fqn, start, end, cmds) =
        commands.finish().map_err(|e| CliError::runtime(format!("{}: {e}", a.bag.display())))?;
    let duration = (end - start) as f64 * 1e-9;
    let r = resim::run(&p, &map, &fqn, start, duration, &cmds, &a.out).map_err(bag_err)?;
    if a.json {
        println!("{}", serde_json::to_string(&r).map_err(CliError::runtime)?);
    } else {
        eprintln!(
            "resimulated {:.3} s of {} from {} commands ({} rejected): {} messages in {}",
            r.simulated_s,
            fqn,
            cmds.len(),
            r.commands_rejected,
            r.messages,
            a.out.display()
        );
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct RecoverArgs {
    /// A recording cut short (e.g. by SIGKILL) or damaged: a bag directory or a .mcap file.
    bag: PathBuf,
    /// Where to write the readable part, with summary and indexes: a new .mcap file for
    /// a file, a new bag directory (with a rebuilt metadata.yaml) for a directory.
    #[arg(long)]
    out: PathBuf,
}

/// `out` must not lie inside the bag directory `bag`: the tools would take it for one
/// of the bag's files next time.
fn not_inside(name: &str, out: &Path, bag: &bag_dir::BagFiles) -> CliResult {
    let dir = if bag.is_dir { std::fs::canonicalize(&bag.path).ok() } else { None };
    let parent = out.parent().map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p });
    let out_dir = parent.and_then(|p| std::fs::canonicalize(p).ok());
    match (dir, out_dir) {
        (Some(d), Some(o)) if o.starts_with(&d) => Err(CliError::usage(format!(
            "{name} {} is inside the bag directory {}: give a path outside it",
            out.display(),
            bag.path.display()
        ))),
        _ => Ok(()),
    }
}

/// What one recovered file held.
struct Recovered {
    messages: usize,
    damage: Option<String>,
}

/// Copies the readable messages (and metadata records) of `input` into a new complete
/// file `out`, streaming, and counts them into `stats` as its file `stats.files.last()`.
fn recover_file(input: &Path, out: &Path, create_new: bool, stats: &mut BagStats) -> Result<Recovered, BagError> {
    let mut w = if create_new {
        BagWriter::create_new(out, Compression::DEFAULT, &[])?
    } else {
        BagWriter::create(out, Compression::DEFAULT, &[])?
    };
    // topic → (writer's index, stats' index, sequence)
    let mut index: BTreeMap<String, (usize, usize, u32)> = BTreeMap::new();
    let mut failed = None;
    let opts = ScanOptions { strict: false, messages: true };
    let end = scan_file(input, opts, |e| {
        let r = match e {
            // The recovered file gets its own `rosbag2` record (its counts) when it closes.
            Event::Metadata { name, .. } if name == hypoid_bag::bag::ROSBAG2_METADATA => Ok(()),
            Event::Metadata { name, values } => w.write_metadata(name, values.clone()),
            Event::Message { msg, channel } => (|| {
                let slot = match index.get_mut(&msg.topic) {
                    Some(s) => s,
                    None => {
                        let spec = TopicSpec {
                            topic: channel.topic.clone(),
                            schema_name: channel.schema_name.clone(),
                            schema: channel.schema.clone(),
                            type_hash: channel.metadata.get("topic_type_hash").cloned().unwrap_or_default(),
                            // The recorded offer, kept; reliable where it cannot be read.
                            qos: channel
                                .metadata
                                .get("offered_qos_profiles")
                                .and_then(|t| Qos::from_offered_qos_profiles(t))
                                .unwrap_or(Qos::RELIABLE),
                        };
                        let k = w.add_topic(&spec)?;
                        let j = stats.topic_index(&spec);
                        index.entry(msg.topic.clone()).or_insert((k, j, 0))
                    }
                };
                slot.2 = slot.2.wrapping_add(1);
                w.write(slot.0, slot.2, msg.log_time, msg.publish_time, &msg.data)?;
                if let Some(f) = stats.files.last_mut() {
                    f.add(slot.1, msg.log_time, 1);
                }
                Ok(())
            })(),
        };
        match r {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                failed = Some(e);
                ControlFlow::Break(())
            }
        }
    })?;
    if let Some(e) = failed {
        return Err(e);
    }
    w.finish()?;
    Ok(Recovered { messages: end.messages, damage: end.damage })
}

pub fn recover(a: RecoverArgs) -> CliResult {
    let bag = bag_dir::files(&a.bag).map_err(bag_err)?;
    let inputs: Vec<(String, PathBuf)> = bag.files.iter().map(|f| ("BAG".to_string(), f.clone())).collect();
    limits::not_an_input("--out", &a.out, &inputs)?;
    not_inside("--out", &a.out, &bag)?;
    if !bag.is_dir {
        limits::out_extension("--out", &a.out, &BAG_OUT)?;
        let mut stats = BagStats { topics: vec![], files: vec![FileStats::default()] };
        let r = recover_file(&a.bag, &a.out, false, &mut stats).map_err(bag_err)?;
        match r.damage {
            Some(d) => eprintln!("recovered {} messages up to the damage ({d}) into {}", r.messages, a.out.display()),
            None => eprintln!("{} was intact: {} messages copied to {}", a.bag.display(), r.messages, a.out.display()),
        }
        return Ok(());
    }
    if a.out.extension().is_some_and(|e| e == "mcap") {
        return Err(CliError::usage(format!(
            "--out {}: BAG is a bag directory, so --out names the new bag directory (without .mcap)",
            a.out.display()
        )));
    }
    bag_dir::create(&a.out).map_err(|e| {
        CliError::runtime(format!(
            "{}: cannot create: {e}{}",
            a.out.display(),
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                " (recover never writes into an existing path)"
            } else {
                ""
            }
        ))
    })?;
    let mut stats = BagStats::default();
    let mut n = 0u64;
    for f in &bag.files {
        // A file cut before its header reached the disk holds nothing to recover.
        if std::fs::metadata(f).map(|m| m.len()).unwrap_or(0) == 0 {
            eprintln!("{}: empty (cut before anything reached it): left out", f.display());
            continue;
        }
        let out = bag_dir::split_file(&a.out, n);
        stats.files.push(FileStats {
            path: out.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            ..Default::default()
        });
        let r = recover_file(f, &out, true, &mut stats).map_err(bag_err)?;
        match r.damage {
            Some(d) => eprintln!(
                "{}: recovered {} messages up to the damage ({d}) into {}",
                f.display(),
                r.messages,
                out.display()
            ),
            None => eprintln!("{}: intact, {} messages copied to {}", f.display(), r.messages, out.display()),
        }
        n += 1;
    }
    metadata_yaml::write(&a.out, &stats.metadata()).map_err(CliError::runtime)?;
    let total: u64 = stats.files.iter().map(FileStats::total).sum();
    eprintln!("{}: {} files, {total} messages, metadata.yaml rebuilt", a.out.display(), stats.files.len());
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// A bag directory (its files in split order) or a single .mcap file.
    bag: PathBuf,
    /// Playback rate (2 = twice as fast; 0.001–1e6).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    rate: f64,
    /// Start again at the end, until interrupted.
    #[arg(long = "loop")]
    repeat: bool,
    /// Only these topics.
    #[arg(long, num_args = 1..)]
    topics: Vec<String>,
    /// Publish /clock from the recording's time.
    #[arg(long)]
    clock: bool,
    /// Node name of the replayer.
    #[arg(long, default_value = "hypoid_dynamics_replay")]
    node_name: String,
    /// Seconds to wait after creating the publishers, before the first message, for
    /// subscribers to match (as `ros2 bag play --delay`; what is published before a
    /// subscriber matched is not delivered to it). 0–3600.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    delay: f64,
}

pub fn replay(a: ReplayArgs) -> CliResult {
    limits::within("--rate", a.rate, limits::REPLAY_RATES.0, limits::REPLAY_RATES.1, "")?;
    limits::within("--delay", a.delay, 0.0, 3600.0, " s")?;
    hypoid_node::node::init_logging(None);
    let domain = hypoid_node::node::domain_id().map_err(CliError::usage)?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(CliError::runtime)?;
    }
    let cfg = hypoid_node::replay::ReplayConfig {
        rate: a.rate,
        repeat: a.repeat,
        topics: a.topics,
        clock: a.clock,
        node_name: a.node_name,
        delay: a.delay,
        domain,
        localhost_only: hypoid_node::node::localhost_only(),
    };
    let n = hypoid_node::replay::run(&a.bag, &cfg, &stop).map_err(CliError::runtime)?;
    eprintln!("replayed {n} messages from {}", a.bag.display());
    Ok(())
}
