//! Is DDS alive? rustdds runs its protocol in two threads of its own, the participant's
//! event loop ("RustDDS Participant N event loop") and discovery ("RustDDS discovery
//! thread"). If either exits (as 0.15.1's did on EINTR before the vendored patch, or on
//! any error it treats as fatal), publishing goes on silently into a void. rustdds has
//! no API for their liveness, so this reads the kernel's list of the process's threads.
//! Linux names a thread with its first 15 bytes.

/// The kernel's names of this process's threads (Linux; empty elsewhere).
pub fn thread_names() -> Vec<String> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return vec![] };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("comm")).ok())
        .map(|s| s.trim_end().to_string())
        .collect()
}

/// The rustdds threads among them.
pub fn dds_thread_names() -> Vec<String> {
    thread_names().into_iter().filter(|n| n.starts_with("RustDDS")).collect()
}

/// Both rustdds threads running: `Some(true)`; one or both gone: `Some(false)`; cannot
/// tell on this system: `None`.
pub fn dds_threads_alive() -> Option<bool> {
    let names = thread_names();
    if names.is_empty() {
        return None;
    }
    let has = |prefix: &str| names.iter().any(|n| n.starts_with(prefix));
    Some(has("RustDDS Partici") && has("RustDDS discove"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sees_this_thread_by_name() {
        let h = std::thread::Builder::new()
            .name("watchdog-probe".into())
            .spawn(|| thread_names().iter().any(|n| n == "watchdog-probe"))
            .expect("spawn");
        assert_eq!(h.join().ok(), Some(true));
        // No participant in this process: DDS is not alive.
        assert_eq!(dds_threads_alive(), Some(false));
    }
}
