//! Stepper axes, microstep planner, controller wire protocol, serial transport and virtual controller.

pub mod axis;
pub mod planner;
