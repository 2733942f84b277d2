//! # brickplan-shared
//!
//! The core of brickplan: it plans physically executable LEGO assembly
//! sequences. Data flows one way:
//!
//! 1. a target [`grid::Shape`] (voxels) and a [`brick::Library`] with an
//!    [`brick::Inventory`] enter, usually read by [`format`];
//! 2. [`env`] holds the state of a build (the paper's MDP) over an
//!    [`assembly::Assembly`];
//! 3. [`mask`] decides which [`placement::Placement`]s are valid
//!    (task, collision, inventory, operability, stability), with
//!    [`stability`] solving StableLego's force model as an LP exactly (a
//!    warm-started simplex that follows the build brick by brick);
//! 4. [`plan`] searches the masked actions for a complete sequence;
//! 5. the plan leaves through [`format`] and can be re-checked step by step
//!    with [`mask::check_plan`].
//!
//! The crate compiles to native code and to `wasm32-unknown-unknown`: it uses
//! no threads, files or clocks. Time limits enter as a [`plan::Budget`].

pub mod assembly;
pub mod audit;
pub mod brick;
pub mod colour;
pub mod env;
pub mod error;
pub mod format;
pub mod generate;
pub mod grid;
pub mod instructions;
pub mod learn;
pub mod limits;
pub mod mask;
pub mod metrics;
pub mod placement;
pub mod plan;
pub mod rng;
pub mod robot;
pub mod service;
pub mod stability;

pub use error::{Error, Result};
