//! The recordings of a run (README "Looking at a run"): `run.mcap` for Foxglove ([`super::mcap_file`]) and
//! `frames/NNNNNN.vtu` + `run.pvd` for ParaView ([`super::vtk`]), driven by one [`Recorder`].
//!
//! A frame is taken at the initial state, at the first output row at or after each multiple of
//! `output.frame_every`, and at the end: the last output row whose state passed the divergence checks (the
//! final state of a completed or interrupted run, the state just before the blow-up of a diverged one).

use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::mcap_file::McapRecording;
use super::vtk;
use crate::engine::State;
use crate::scene::Scene;

/// The per-point fields of a frame after the position `x, y, z`, in [`Frame::points`] order.
pub const FIELDS: [&str; 5] = ["damage", "plastic_strain", "temperature", "failed", "speed"];

/// Values per point in [`Frame::points`]: position and [`FIELDS`].
pub const POINT_LEN: usize = 3 + FIELDS.len();

/// One particle snapshot, in f32: per particle the current position `x = X + u` [m], damage, effective
/// plastic strain, temperature [K], failed (0 or 1) and speed `|v|` [m/s]. Held as the run.mcap message
/// that carries it (`mcap_file::cloud_head`, then the points as little-endian f32), so that recording it
/// takes no second copy of the points (11.5 MB in the 366k bar, on top of the run's host state).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Simulated time [s].
    pub time: f64,
    pub step: u64,
    /// The encoded foxglove.PointCloud; the points are its last `POINT_BYTES * len()` bytes.
    message: Vec<u8>,
    /// Where the points start in `message`.
    start: usize,
}

/// Bytes of one point in a frame.
const POINT_BYTES: usize = 4 * POINT_LEN;

impl Frame {
    /// The frame of a state.
    pub fn new(scene: &Scene, st: &State) -> Frame {
        let n = st.len();
        let mut message = super::mcap_file::cloud_head(st.time, n * POINT_BYTES);
        let start = message.len();
        for i in 0..n {
            let (x, u, v) = (scene.x0[i], st.u[i], st.v[i]);
            let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let failed = if st.failed[i] { 1.0 } else { 0.0 };
            for a in [x[0] + u[0], x[1] + u[1], x[2] + u[2], st.d[i], st.ep[i], st.temp[i], failed, speed] {
                message.extend_from_slice(&(a as f32).to_le_bytes());
            }
        }
        Frame { time: st.time, step: st.step, message, start }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        (self.message.len() - self.start) / POINT_BYTES
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The points: position and [`FIELDS`].
    pub fn points(&self) -> impl ExactSizeIterator<Item = [f32; POINT_LEN]> + '_ {
        self.message[self.start..]
            .chunks_exact(POINT_BYTES)
            .map(|p| std::array::from_fn(|k| f32::from_le_bytes([p[4 * k], p[4 * k + 1], p[4 * k + 2], p[4 * k + 3]])))
    }

    /// The encoded foxglove.PointCloud message (`mcap_file::McapRecording::frame`).
    pub fn message(&self) -> &[u8] {
        &self.message
    }
}

/// Which output rows become frames: the first at or after each multiple of `every`.
#[derive(Clone, Copy, Debug)]
struct Clock {
    every: f64,
    /// The next multiple of `every` due.
    next: u64,
}

impl Clock {
    /// Relative slack on a multiple, so that a row landing on it in floating point counts as at it.
    const SLACK: f64 = 1e-9;

    /// The clock after a frame at time `t` (none yet: `t < 0`).
    fn after(every: f64, t: f64) -> Clock {
        let next = if t < 0.0 { 0 } else { (t / every + Self::SLACK).floor() as u64 + 1 };
        Clock { every, next }
    }

    fn due(&self, t: f64) -> bool {
        t >= (self.next as f64 - Self::SLACK) * self.every
    }
}

/// Records a run's frames and series rows into `run.mcap`, `frames/` and `run.pvd`. Drive it with
/// [`Recorder::series`] at every output row, [`Recorder::good`] once the row's state has passed the
/// divergence checks, and [`Recorder::finish`] at the end.
pub struct Recorder {
    dir: PathBuf,
    clock: Clock,
    mcap: McapRecording,
    /// `(simulated time, file name under frames/)` of the frames written, in order.
    frames: Vec<(f64, String)>,
    /// The frame of the last good row when it is not among the frames written.
    last_good: Option<Frame>,
    /// Series rows recorded.
    rows: usize,
}

/// How far a recording has gone (kept in a checkpoint): series rows and frames written so far, not counting
/// the final frame that [`Recorder::finish`] may add.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mark {
    pub rows: usize,
    pub frames: usize,
}

impl Recorder {
    /// Starts the recordings of a new run in `dir` (frames/ emptied) for a series of columns `header`.
    pub fn create(dir: &Path, scene: &Scene, frame_every: f64, header: &[&str]) -> io::Result<Recorder> {
        let frames_dir = dir.join("frames");
        if frames_dir.exists() {
            std::fs::remove_dir_all(&frames_dir)?;
        }
        std::fs::create_dir_all(&frames_dir)?;
        let mcap = McapRecording::create(dir, scene, frame_every, header)?;
        Ok(Recorder { dir: dir.to_path_buf(), clock: Clock::after(frame_every, -1.0), mcap, frames: vec![], last_good: None, rows: 0 })
    }

    /// Continues the recordings in `dir` of a run resumed from a checkpoint taken at `mark` with `state`:
    /// run.mcap is rebuilt from the existing one (the unfinished partial file of an interrupted run, read up
    /// to where it is readable, else the finished run.mcap) with its first `mark.rows` series rows and
    /// `mark.frames` frames; later frames of frames/ are removed and run.pvd is rewritten without them. So a
    /// resumed run records what the uninterrupted run records (the final frame an interrupted run adds is
    /// dropped); `state` becomes the last good frame unless it is the last frame kept.
    pub fn resume(dir: &Path, scene: &Scene, frame_every: f64, header: &[&str], mark: Mark, state: &State) -> io::Result<Recorder> {
        let mcap = McapRecording::resume(dir, scene, frame_every, header, mark)?;
        let frames_dir = dir.join("frames");
        std::fs::create_dir_all(&frames_dir)?;
        let frames: Vec<(f64, String)> = vtk::read_pvd(dir)?.into_iter().take(mark.frames).collect();
        for entry in std::fs::read_dir(&frames_dir)? {
            let name = entry?.file_name().to_string_lossy().into_owned();
            if !frames.iter().any(|(_, f)| *f == name) {
                std::fs::remove_file(frames_dir.join(&name))?;
            }
        }
        vtk::write_pvd(dir, &frames)?;
        let last = frames.last().map_or(-1.0, |f| f.0);
        let last_good = (last != state.time).then(|| Frame::new(scene, state));
        Ok(Recorder { dir: dir.to_path_buf(), clock: Clock::after(frame_every, last), mcap, frames, last_good, rows: mark.rows })
    }

    /// How far the recording has gone, for a checkpoint.
    pub fn mark(&self) -> Mark {
        Mark { rows: self.rows, frames: self.frames.len() }
    }

    /// At every output row: its series values (in the header's order; the first is `t_s`).
    pub fn series(&mut self, values: &[f64]) -> io::Result<()> {
        self.rows += 1;
        self.mcap.series(values)
    }

    /// Once an output row's state has passed the divergence checks: a frame if one is due, else kept as
    /// the last good frame for [`Recorder::finish`].
    pub fn good(&mut self, scene: &Scene, st: &State) -> io::Result<()> {
        self.last_good = None; // one frame at a time (the 366k bar's is 12 MB)
        let frame = Frame::new(scene, st);
        if self.clock.due(st.time) {
            self.last_good = None;
            self.write(&frame)?;
        } else {
            self.last_good = Some(frame);
        }
        Ok(())
    }

    /// Puts everything recorded so far on disk (e.g. at a checkpoint, so that a resumed run finds it).
    pub fn flush(&mut self) -> io::Result<()> {
        self.mcap.flush()
    }

    /// Ends the recordings: the last good frame, if not yet written, is the final frame; run.mcap is
    /// finished and renamed into place.
    pub fn finish(mut self) -> io::Result<()> {
        if let Some(frame) = self.last_good.take() {
            self.write(&frame)?;
        }
        self.mcap.finish()
    }

    fn write(&mut self, frame: &Frame) -> io::Result<()> {
        let name = format!("{:06}.vtu", self.frames.len());
        vtk::write_vtu(&self.dir.join("frames"), &name, frame)?;
        self.frames.push((frame.time, name));
        vtk::write_pvd(&self.dir, &self.frames)?;
        self.mcap.frame(frame)?;
        self.clock = Clock::after(self.clock.every, frame.time);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Clock;

    #[test]
    fn frames_at_the_first_row_at_or_after_each_multiple() {
        // Rows every 0.3 us, frames every 1 us: 0, 1.2, 2.1 (2.1 >= 2), 3.0 (on the multiple, rounded).
        let mut clock = Clock::after(1e-6, -1.0);
        let mut taken = vec![];
        for k in 0..=11 {
            let t = k as f64 * 0.3e-6;
            if clock.due(t) {
                taken.push(k);
                clock = Clock::after(1e-6, t);
            }
        }
        assert_eq!(taken, vec![0, 4, 7, 10]);
    }
}
