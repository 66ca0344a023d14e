//! The README's topic table says what the node's topic table (hypoid_messages::topics)
//! says: every topic the node publishes or subscribes to is in it with its type, and it
//! lists no other.

use std::collections::BTreeSet;

use hypoid_messages::topics::{topic_table, Durability, Qos, Reliability};

/// (topic, type, QoS cell) of the README's table: the rows between `| topic | type |` and the
/// first line that is not a table row; a cell may name several topics in backticks.
fn readme_rows() -> BTreeSet<(String, String, String)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).expect("README.md");
    let mut rows = BTreeSet::new();
    let mut lines = text.lines().skip_while(|l| !l.starts_with("| topic | type |")).skip(2);
    for line in lines.by_ref().take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (topics, ty, qos) = (cells[1], cells[2], cells[3]);
        for t in topics.split('`').skip(1).step_by(2) {
            rows.insert((t.to_string(), ty.to_string(), qos.to_string()));
        }
    }
    rows
}

#[test]
fn the_readme_topic_table_is_the_nodes() {
    let relative = |n: &str| n.strip_prefix("~/").unwrap_or(n).to_string();
    let table = topic_table(relative, &["<name>".into()], Qos::RELIABLE);
    // The topics `scalar_qos` moves: best effort when it asks, reliable by default.
    let asked = topic_table(relative, &["<name>".into()], Qos::BEST_EFFORT);
    let node: BTreeSet<(String, String, String)> = table
        .iter()
        .zip(&asked)
        .map(|(t, a)| {
            assert_eq!(t.qos.depth, a.qos.depth);
            let qos = if a.qos != t.qos {
                format!("`scalar_qos` (default reliable), keep last {}", t.qos.depth)
            } else {
                let reliability = match t.qos.reliability {
                    Reliability::Reliable => "reliable",
                    Reliability::BestEffort => "best effort",
                };
                let durability = match t.qos.durability {
                    Durability::Volatile => "",
                    Durability::TransientLocal => ", transient local",
                };
                format!("{reliability}{durability}, keep last {}", t.qos.depth)
            };
            (t.topic.clone(), t.schema_name.clone(), qos)
        })
        .collect();
    let readme = readme_rows();
    assert!(!readme.is_empty(), "no topic table found in README.md");
    let missing: Vec<_> = node.difference(&readme).collect();
    let extra: Vec<_> = readme.difference(&node).collect();
    assert!(missing.is_empty(), "topics of the node missing from README.md's table: {missing:?}");
    assert!(extra.is_empty(), "README.md's table lists topics the node does not have: {extra:?}");
}
