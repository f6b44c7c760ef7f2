//! The f64 reference physics: pure functions of one particle or pair, one module per law.
pub mod damage;
pub mod em;
pub mod fracture;
pub mod kernel;
pub mod kinematics;
pub mod material;
pub mod stabilisation;
pub mod stress;
