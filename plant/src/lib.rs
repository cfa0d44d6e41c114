//! # spinal-plant
//!
//! A Rust multibody quadruped with contact springs on terrain, knowing nothing of the controller.
//!
//! - [`robot`]: the robot descriptions (URDF + simulation extras), five built in.
//! - [`model`] and [`dynamics`]: the kinematic tree; articulated-body forward dynamics, with the
//!   composite-rigid-body algorithm as a cross-check.
//! - [`terrain`] and [`contact`]: the ground and the contact springs.
//! - [`plant`]: the pipeline of one step ([`Plant::advance`]), a file per stage; [`config`]: its settings;
//!   [`sensors`]: what the controller may read.
//!
//! ```
//! use spinal_plant::{Plant, PlantConfig, robot::Robot, terrain::Terrain};
//! let robot = Robot::builtin("tekken2").unwrap();
//! let mut plant = Plant::new(robot, Terrain::default(), PlantConfig::default()).unwrap();
//! plant.advance(0.01).unwrap();
//! assert!(plant.sensors().legs.iter().all(|leg| leg.foot_contact));
//! ```

pub mod config;
pub mod contact;
pub mod dynamics;
pub mod error;
pub mod mjcf;
pub mod model;
pub mod pinocchio;
pub mod plant;
pub mod robot;
pub mod scenario;
pub mod sensors;
pub mod spatial;
pub mod terrain;

pub use config::{Integrator, PlantConfig, STANDARD_GRAVITY, SensorNoise};
pub use error::{DescriptionError, Divergence, KeyError, ScenarioError};
pub use model::{Base, Model};
pub use plant::{GroundTruth, Load, Plant, PlantError, PlantSnapshot};
