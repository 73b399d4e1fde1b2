//! Stepper axes, microstep planner, controller wire protocol, serial transport and virtual controller.

pub mod axis;
pub mod bandwidth;
pub mod controller;
pub mod planner;
pub mod protocol;
pub mod transport;
pub mod virtual_controller;
