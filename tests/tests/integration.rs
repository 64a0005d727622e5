//! The integration tests, one executable: every test that spawns the real binaries (`cosim`,
//! `plant`, `guidance`, `monitor`, a brought guidance) or flies the libraries' closed loop.
//!
//! One executable rather than one per file, so that the tests of every file share one pool of
//! test threads and one CPU gate ([`tests::cpu`]): the real-time flights, mostly idle, fly
//! side by side with each other instead of one file after another, and the lockstep tests
//! keep both cores busy. Every test still has its own run ids and scratch folder
//! ([`tests::scratch`] refuses a tag used twice in the process) and cleans up when it fails.
//!
//! `alloc` stays an executable of its own: its counting global allocator would count the
//! other tests' threads.

mod common;
mod faultkit;
mod sdk_env;

mod actuator_faults;
mod bad_input;
mod bad_messages;
mod best_bound;
mod bring_your_own;
mod campaign;
mod campaign_best;
mod campaign_brought;
mod campaign_engine;
mod campaign_input;
mod campaign_scripts;
mod closed_loop;
mod cosim_flights;
mod early_death;
mod fault_detection;
mod fault_perturbations;
mod faults;
mod launcher;
mod lockstep_load;
mod python_sdk;
mod run_id_owner;
mod survive;
mod table;
mod two_users;
mod worker;
