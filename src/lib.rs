//! ringsph: Total Lagrangian SPH for necking and fragmentation of expanding metal rings.
//!
//! Data flows one way: `config` -> `scene` -> `engine` -> `State` -> `analysis` -> `output`.
pub mod accuracy;
pub mod analysis;
pub mod bench;
pub mod calibrate;
pub mod compare;
pub mod config;
pub mod engine;
pub mod ensemble;
pub mod loading;
pub mod output;
pub mod physics;
pub mod ring1d;
pub mod run;
pub mod scene;
