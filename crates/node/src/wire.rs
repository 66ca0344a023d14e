//! CDR payloads of messages as ROS 2 sends them, for the recorder, the engine's batches
//! and `resim`.

use log::error;

/// [`cdr_payload`] into `buf` (emptied first), reusing its storage: the recorder
/// serialises thousands of messages a second, and a fresh `Vec` for each put the
/// allocator on its thread as often.
pub fn cdr_payload_into<M: serde::Serialize>(m: &M, buf: &mut Vec<u8>) {
    buf.clear();
    buf.extend_from_slice(&[0u8, 1, 0, 0]);
    if let Err(e) = cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut *buf, m) {
        error!("CDR serialisation failed: {e}");
        buf.truncate(4);
    }
}

/// The CDR payload of a message as ROS 2 sends it (little-endian encapsulation).
pub fn cdr_payload<M: serde::Serialize>(m: &M) -> Vec<u8> {
    let mut out = vec![0u8, 1, 0, 0];
    match cdr_encoding::to_vec::<_, byteorder::LittleEndian>(m) {
        Ok(body) => out.extend_from_slice(&body),
        Err(e) => error!("CDR serialisation failed: {e}"),
    }
    out
}
