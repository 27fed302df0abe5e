//! keelsim: a 3D combined finite–discrete element (FEM–DEM) simulator of ridge-keel
//! punch-through tests on floating ice rubble. The method is in `docs/method.md`, which the module docs cite
//! by section ("method §2.3").
//!
//! Modules, by concept of the method:
//! - [`geometry`]: blocks, tetrahedra, mass properties, polygon clipping;
//! - [`contact`]: the potential contact force, damping, friction, boundaries;
//! - [`broad_phase`]: parry BVH over blocks and the neighbour list with a safety margin;
//! - [`dynamics`]: rigid-body state, the integrator, the critical time step;
//! - [`scene`]: walls, sheet, indenter, buoyancy;
//! - [`scenario`]: TOML scenario files and their validation;
//! - [`world`]: the simulation and its step, as one visible stage list;
//! - [`output`]: CSV and VTK writers;
//! - [`bench`]: the `keelsim bench` measurements.

pub mod adapter;
pub mod analysis;
pub mod bench;
pub mod broad_phase;
pub mod checkpoint;
pub mod contact;
pub mod crosscheck;
pub mod dynamics;
pub mod experiment;
pub mod extremes;
pub mod geometry;
pub mod output;
pub mod progress;
pub mod punch;
pub mod report;
pub mod run;
pub mod scenario;
pub mod scene;
pub mod svg;
pub mod sweep;
pub mod world;
