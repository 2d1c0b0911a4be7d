//! One integration-test binary (ripgrep style): every module below is a test group.

mod common;

mod body;
mod camera;
mod cli;
mod conformance;
mod constraints;
mod curves;
mod dataset;
mod explore;
mod exposure;
mod fast;
mod faults;
mod frontier;
mod fuzz;
mod fuzz_ccsds;
mod golden;
mod images;
mod kinematics;
mod mapping;
mod mission;
mod newcomer;
mod optimize;
mod path_rows;
mod plan;
mod rail_curve;
mod refine;
mod relabel;
mod robot;
mod urdf;
mod verdict;
mod view;
