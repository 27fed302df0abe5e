//! keelsim: a 3D combined finite–discrete element (FEM–DEM) simulator of ridge-keel
//! punch-through tests on floating ice rubble. The method is in `docs/method.md`, which the module docs cite
//! by section ("method §2.3").
//!
//! Modules, layer by layer (each uses only the layers above it in this list):
//!
//! The engine
//! - [`geometry`]: blocks, tetrahedra, mass properties, polygon clipping;
//! - [`contact`]: the potential contact force, damping, friction, boundaries;
//! - [`broad_phase`]: parry BVH over blocks and the neighbour list with a safety margin;
//! - [`adapter`]: where nalgebra types meet parry's glam types;
//! - [`dynamics`]: rigid-body state, the integrator, the critical time step;
//! - [`scene`]: walls, sheet, indenter, buoyancy, water drag, the rubble's release layout;
//! - [`world`]: the simulation and its step, as one visible stage list;
//! - [`checkpoint`]: saved states (a rubble, a checkpoint) that continue bitwise;
//! - [`output`]: CSV and VTK writers; [`run`]: a plain run's step loop and records.
//!
//! The rules and the setup
//! - [`analysis`]: the method §4 rules (plateau F_MAX, keel h and h_δ0, porosity, τ_δ0, fields,
//!   keel bottom, failure angle), pure functions, and the keel of a world ([`analysis::keel`]);
//! - [`settings`]: what each phase takes (generation, punch, rapier numerics);
//! - [`scenario`]: TOML scenario files (their tables in `scenario::file`), their validation
//!   and the scene they build.
//!
//! The experiment
//! - [`experiment`]: generation, punch, the rapier cross-check model, the phases' shared
//!   plumbing, the setup resolved once from a scenario and the overrides
//!   ([`experiment::setup`]) and the run folder ([`experiment::run_folder`]);
//! - [`progress`]: progress bars and log lines of long phases.
//!
//! Analysis, reports, ensembles
//! - [`report`]: the analysis of a run folder (summary.json, CSVs, figures);
//! - [`stats`]: means, sd, confidence intervals; [`figure`]: the figures;
//! - [`sweep`]: ensembles of runs, their reports, locks and cluster scripts;
//! - [`extremes`]: stability at the corners of the parameter ranges; [`bench`](mod@bench): `keelsim bench`.

pub mod adapter;
pub mod analysis;
pub mod bench;
pub mod broad_phase;
pub mod checkpoint;
pub mod contact;
pub mod dynamics;
pub mod experiment;
pub mod extremes;
pub mod figure;
pub mod geometry;
pub mod output;
pub mod progress;
pub mod report;
pub mod run;
pub mod scenario;
pub mod scene;
pub mod settings;
pub mod stats;
pub mod sweep;
pub mod world;
