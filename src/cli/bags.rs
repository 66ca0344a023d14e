//! `info`, `resim`, `recover`: the recording tools.

use std::path::PathBuf;

use super::limits;
use super::{CliError, CliResult, ParamsArg};
use crate::ros::bag::{self, BagError, BagWriter};
use crate::ros::node_params::{Compression, NodeParams};
use crate::ros::recorder::TopicSpec;
use crate::ros::resim;

fn bag_err(e: BagError) -> CliError {
    CliError::runtime(e)
}

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// The MCAP file.
    bag: PathBuf,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// `--out` of the tools that write a recording.
const BAG_OUT: [(&str, &str); 1] = [("mcap", "an MCAP recording")];

pub fn info(a: InfoArgs) -> CliResult {
    let i = match bag::info(&a.bag) {
        Ok(i) => i,
        Err(BagError::Corrupt { detail, .. }) => return Err(damaged(&a.bag, &detail)),
        Err(e) => return Err(bag_err(e)),
    };
    if a.json {
        println!("{}", serde_json::to_string(&i).map_err(CliError::runtime)?);
        return Ok(());
    }
    let fmt_t = |ns: u64| {
        humantime::format_rfc3339_nanos(std::time::UNIX_EPOCH + std::time::Duration::from_nanos(ns)).to_string()
    };
    println!("Files:             {}", i.path);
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
    println!("Topic information:");
    for (t, ty, n, enc) in &i.topics {
        println!("  Topic: {t} | Type: {ty} | Count: {n} | Serialization Format: {enc}");
    }
    Ok(())
}

/// A recording that cannot be read strictly: how much of it `recover` gets back.
fn damaged(path: &std::path::Path, detail: &str) -> CliError {
    let readable = match bag::read(path, false) {
        Ok((msgs, _, _)) if !msgs.is_empty() => format!(
            "{} messages are readable up to the damage: `hypoid_dynamics recover {} --out FIXED.mcap` copies them \
             into a complete file",
            msgs.len(),
            path.display()
        ),
        _ => "no message is readable before the damage".to_string(),
    };
    CliError::runtime(format!("{}: truncated or corrupt ({detail}); {readable}", path.display()))
}

#[derive(clap::Args, Debug)]
pub struct ResimArgs {
    /// Recording whose command topics drive the model.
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
    let mut map = crate::config::default_map();
    if let Some(r) = &recorded {
        crate::config::merge_into(&mut map, r.clone())?;
    }
    if let Some(f) = &a.params.params {
        crate::config::merge_into(&mut map, crate::config::load_given(f, "hypoid_dynamics")?)?;
    }
    for s in &a.params.set {
        let (k, v) = s
            .split_once(":=")
            .filter(|(k, _)| !k.is_empty())
            .ok_or_else(|| CliError::usage(format!("-p `{s}`: expected NAME:=VALUE, e.g. limits.max_speed:=1500")))?;
        if !map.contains_key(k) {
            return Err(crate::config::ConfigError::Unknown { key: k.to_string() }.into());
        }
        let value = crate::config::parse_override_value(k, v)?;
        map.insert(k.to_string(), value);
    }
    if recorded.is_none() && a.params.params.is_none() && a.params.set.is_empty() {
        eprintln!("{}: carries no parameters; resimulating with the built-in defaults", a.bag.display());
    }
    let mut inputs = a.params.inputs(&map);
    inputs.push(("BAG".into(), a.bag.clone()));
    limits::not_an_input("--out", &a.out, &inputs)?;
    let p = NodeParams::from_map(&map)?;
    let (msgs, _, _) = bag::read(&a.bag, true).map_err(bag_err)?;
    let (fqn, start, end, cmds) =
        resim::commands_of(&msgs).map_err(|e| CliError::runtime(format!("{}: {e}", a.bag.display())))?;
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
    /// A recording cut short (e.g. by SIGKILL) or damaged.
    bag: PathBuf,
    /// Where to write the readable part, with summary and indexes.
    #[arg(long)]
    out: PathBuf,
}

pub fn recover(a: RecoverArgs) -> CliResult {
    limits::out_extension("--out", &a.out, &BAG_OUT)?;
    limits::not_an_input("--out", &a.out, &[("BAG".into(), a.bag.clone())])?;
    let (msgs, channels, damage) = bag::read(&a.bag, false).map_err(bag_err)?;
    let topics: Vec<TopicSpec> = channels
        .by_topic
        .iter()
        .map(|(t, (name, schema, _, meta))| TopicSpec {
            topic: t.clone(),
            schema_name: name.clone(),
            schema: schema.clone(),
            type_hash: meta.get("topic_type_hash").cloned().unwrap_or_default(),
        })
        .collect();
    let mut w = BagWriter::create(&a.out, Compression::Zstd, &topics).map_err(bag_err)?;
    let mut seq = vec![0u32; topics.len()];
    for m in &msgs {
        let i = topics.iter().position(|t| t.topic == m.topic).unwrap_or(0);
        seq[i] = seq[i].wrapping_add(1);
        w.write(i, seq[i], m.log_time, m.publish_time, &m.data).map_err(bag_err)?;
    }
    w.finish().map_err(bag_err)?;
    match damage {
        Some(d) => eprintln!("recovered {} messages up to the damage ({d}) into {}", msgs.len(), a.out.display()),
        None => eprintln!("{} was intact: {} messages copied to {}", a.bag.display(), msgs.len(), a.out.display()),
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The MCAP file.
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
}

pub fn replay(a: ReplayArgs) -> CliResult {
    limits::within("--rate", a.rate, limits::REPLAY_RATES.0, limits::REPLAY_RATES.1, "")?;
    crate::ros::node::init_logging(None);
    let domain = crate::ros::node::domain_id().map_err(CliError::usage)?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(CliError::runtime)?;
    }
    let cfg = crate::ros::replay::ReplayConfig {
        rate: a.rate,
        repeat: a.repeat,
        topics: a.topics,
        clock: a.clock,
        node_name: a.node_name,
        domain,
        localhost_only: crate::ros::node::localhost_only(),
    };
    let n = crate::ros::replay::run(&a.bag, &cfg, &stop).map_err(CliError::runtime)?;
    eprintln!("replayed {n} messages from {}", a.bag.display());
    Ok(())
}
