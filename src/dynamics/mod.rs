//! Rigid-body dynamics: the state of the blocks (structure of arrays), the explicit
//! integrator, the numerical parameters and the critical time-step estimate (method §2.6).

pub mod integrator;
pub mod params;
pub mod stability;
pub mod state;

pub use params::{Numerics, Physics};
pub use state::Bodies;
