//! Chunk compression of recordings.

/// Chunk compression of recordings, with its level (`record.compression_level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// zstd at this level: 1–19 its classic levels, negative its fast levels
    /// (`zstd --fast=N` is −N).
    Zstd(i32),
    /// LZ4 frames at this level: 0–2 its fast mode, 3–12 its high-compression levels.
    Lz4(u32),
    /// Uncompressed chunks.
    None,
}

impl Compression {
    /// zstd at −3, the "Fast" level of the MCAP C++ writer (`mcap::CompressionLevel::Fast`,
    /// which rosbag2's MCAP storage plugin uses): on the node's float64 waveforms it
    /// writes files within 3 % of level 1's size for about a third less of the
    /// recorder's CPU (README, Recording).
    pub const DEFAULT: Compression = Compression::Zstd(Self::ZSTD_DEFAULT_LEVEL);
    pub(crate) const ZSTD_DEFAULT_LEVEL: i32 = -3;
    /// For logs: "zstd level -3", "lz4 level 0", "no".
    pub fn describe(&self) -> String {
        match self {
            Compression::Zstd(l) => format!("zstd level {l}"),
            Compression::Lz4(l) => format!("lz4 level {l}"),
            Compression::None => "no".into(),
        }
    }
}
