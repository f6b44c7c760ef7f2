//! Checkpoints of a run (README "Long runs"): `checkpoint.bin` in the run directory, the latest one only,
//! written atomically. It holds the engine's state (all of [`State`] but the kernels, which the engine's
//! Kernel pass derives from the active pairs on load) and the run loop's [`RunState`].
//!
//! Layout: the magic `RSPHCKPT`, the format version (u32 LE), the crate version (u8 length + UTF-8), the
//! FNV-1a 64 hash of the case's config.toml (u64 LE), the payload's length and FNV-1a 64 hash (u64 LE each),
//! then the payload: postcard (serde) of the engine's name, the state and the run state. Postcard writes f64
//! as its 8 raw bytes, so a loaded state is the saved one bit for bit.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::RunState;
use crate::engine::{EngineKind, State};
use crate::output::write_atomic_with;

/// The checkpoint's file name in a run directory.
pub const FILE: &str = "checkpoint.bin";
const MAGIC: &[u8; 8] = b"RSPHCKPT";
/// Bumped whenever the payload's layout changes; a checkpoint of another format version is refused.
pub const FORMAT_VERSION: u32 = 1;

/// A checkpoint read back, to continue from.
pub struct Checkpoint {
    pub(super) engine: String,
    pub(super) state: State,
    pub(super) run: RunState,
}

#[derive(Serialize)]
struct Saved<'a> {
    engine: &'a str,
    state: &'a State,
    run: &'a RunState,
}

#[derive(Deserialize)]
struct Loaded {
    engine: String,
    state: State,
    run: RunState,
}

impl Checkpoint {
    /// The engine that wrote it (the default engine of a resumed run).
    pub fn engine(&self) -> EngineKind {
        if self.engine == "gpu" { EngineKind::Gpu } else { EngineKind::Cpu }
    }

    /// The step and simulated time [s] it was written at.
    pub fn step_and_time(&self) -> (u64, f64) {
        (self.state.step, self.state.time)
    }
}

/// FNV-1a, 64 bit (an identity check, not a cryptographic one).
pub fn hash(bytes: &[u8]) -> u64 {
    fnv(FNV_START, bytes)
}

const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a of `bytes` continued from `h`.
fn fnv(h: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(h, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// A writer that keeps only the length and the FNV-1a hash of what it is given.
struct Measure {
    len: u64,
    hash: u64,
}

impl std::io::Write for Measure {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.len += buf.len() as u64;
        self.hash = fnv(self.hash, buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Writes `dir/checkpoint.bin` (atomically, replacing the previous one); returns its size in bytes.
/// The payload is serialised twice, first for its length and hash and then into the file, so that no copy
/// of it is held in memory (the 366k bar's is ~0.17 GB).
pub(super) fn write(dir: &Path, config_toml: &str, engine: &str, state: &State, run: &RunState) -> std::io::Result<usize> {
    let saved = Saved { engine, state, run };
    let m = postcard::to_io(&saved, Measure { len: 0, hash: FNV_START }).map_err(std::io::Error::other)?;
    let version = env!("CARGO_PKG_VERSION").as_bytes();
    let mut head = Vec::with_capacity(64);
    head.extend_from_slice(MAGIC);
    head.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    head.push(version.len() as u8);
    head.extend_from_slice(version);
    head.extend_from_slice(&hash(config_toml.as_bytes()).to_le_bytes());
    head.extend_from_slice(&m.len.to_le_bytes());
    head.extend_from_slice(&m.hash.to_le_bytes());
    write_atomic_with(dir, FILE, |w| {
        w.write_all(&head)?;
        let w = postcard::to_io(&saved, w).map_err(std::io::Error::other)?;
        w.flush()
    })?;
    Ok(head.len() + m.len as usize)
}

/// The checkpoint file of run directory `dir`, or why there is none.
pub fn path(dir: &Path) -> Result<PathBuf, String> {
    let p = dir.join(FILE);
    if p.is_file() {
        Ok(p)
    } else {
        Err(format!("--resume {}: no checkpoint ({FILE}) in it; a run leaves one with --checkpoint-every, --steps or Ctrl-C", dir.display()))
    }
}

/// Reads the checkpoint of `dir` for the case whose config.toml is `config_toml`. Refused (with the reason)
/// when it is not a checkpoint, is damaged, is of another format or crate version, or of another case.
pub fn read(dir: &Path, config_toml: &str) -> Result<Checkpoint, String> {
    let p = path(dir)?;
    let name = p.display();
    let bytes = std::fs::read(&p).map_err(|e| format!("{name}: {e}"))?;
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8], String> {
        let s = bytes.get(at..at + n).ok_or_else(|| format!("{name}: truncated (a damaged checkpoint)"))?;
        at += n;
        Ok(s)
    };
    if take(8)? != MAGIC {
        return Err(format!("{name}: not a ringsph checkpoint (no RSPHCKPT magic)"));
    }
    let format = u32::from_le_bytes(take(4)?.try_into().unwrap());
    if format != FORMAT_VERSION {
        return Err(format!("{name}: checkpoint format version {format}; this build reads version {FORMAT_VERSION} only"));
    }
    let n = take(1)?[0] as usize;
    let version = String::from_utf8_lossy(take(n)?).into_owned();
    if version != env!("CARGO_PKG_VERSION") {
        return Err(format!("{name}: written by ringsph {version}; this is ringsph {} (checkpoints do not cross versions)", env!("CARGO_PKG_VERSION")));
    }
    let config = u64::from_le_bytes(take(8)?.try_into().unwrap());
    let expected = hash(config_toml.as_bytes());
    if config != expected {
        return Err(format!(
            "{name}: the checkpoint is of another case: its config hash {config:016x} differs from {expected:016x} of the case being resumed ({}/config.toml)",
            dir.display()
        ));
    }
    let len = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
    let sum = u64::from_le_bytes(take(8)?.try_into().unwrap());
    let payload = take(len)?;
    if hash(payload) != sum {
        return Err(format!("{name}: payload hash mismatch (a damaged checkpoint)"));
    }
    let l: Loaded = postcard::from_bytes(payload).map_err(|e| format!("{name}: unreadable payload ({e})"))?;
    Ok(Checkpoint { engine: l.engine, state: l.state, run: l.run })
}
