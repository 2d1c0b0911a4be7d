//! One integration-test binary (ripgrep style): every module below is a test group.

mod common;

mod camera;
mod cli;
mod constraints;
mod dataset;
mod explore;
mod kinematics;
mod mapping;
mod mission;
mod optimize;
mod refine;
mod robot;
mod urdf;
mod view;
