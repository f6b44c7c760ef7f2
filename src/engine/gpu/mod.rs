//! The WGSL engine: not built yet in this commit (the cpu engine runs every case).
use std::sync::Arc;

use super::{Engine, Pass, State};
use crate::scene::Scene;

pub enum GpuEngine {}

impl GpuEngine {
    pub fn new(_scene: Arc<Scene>) -> Result<GpuEngine, String> {
        Err("the gpu engine is not built yet".into())
    }
}

impl Engine for GpuEngine {
    fn name(&self) -> &'static str { match *self {} }
    fn adapter(&self) -> String { match *self {} }
    fn load(&mut self, _: &State) { match *self {} }
    fn snapshot(&mut self) -> State { match *self {} }
    fn set_dt(&mut self, _: f64) { match *self {} }
    fn advance(&mut self, _: u64) -> Result<(), String> { match *self {} }
    fn run_pass(&mut self, _: Pass) { match *self {} }
}
