//! The 4-DOF physics core (MODEL.md): ship data, one module per force component, the equations
//! of motion and the approach condition. Nothing here knows of terminals or scripts.

pub mod approach;
pub mod dynamics;
pub mod effects;
pub mod engine;
pub mod file;
pub mod fin;
pub mod forces;
pub mod hull;
pub mod mass;
pub mod math;
pub mod open_water;
pub mod plausibility;
pub mod propeller;
pub mod roll;
pub mod rudder;
pub mod ship;

pub use ship::{Ship, ShipError};
