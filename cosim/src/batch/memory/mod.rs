//! The memory engine's flight: a lockstep flight flown in one thread, the plant's tick
//! ([`plant::tick::PlantTick::step`]) and the guidance driver
//! ([`guidance::driver::GuidanceDriver::on_state`]) alternating exactly as the three processes
//! alternate in lockstep, with no IPC and no files.
//!
//! In lockstep the plant waits for every command, so what a flight flies does not depend on
//! the transport: the memory flight flies the ticks the processes fly, bit for bit. What the
//! monitor would count and record is made by the monitor's own recording rules
//! ([`monitor::recorder::Recorder`]) fed with the tick and cycle reports the loop produces, so
//! a campaign row's counts are the monitor's, not a second reckoning of them.
//!
//! - [`closed_loop`]: the loop ([`fly_lockstep`]) and what it returns ([`Flight`]);
//! - [`reference`]: the references of a job's flights, cached by what they depend on as the
//!   guidance process caches them.
//!
//! Histograms: a memory flight has no transport. Its [`Flight::recorder`] holds what its
//! reports carry: the guidance compute time of every cycle as the guidance measured it
//! (`compute` and its three parts, under the monitor's names), the plant's wake lateness and
//! deadline slack as a lockstep plant reports them (0), and nothing in the histograms of a
//! message's travel (`state_to_guidance`, `command_to_plant`, `end_to_end`: no message
//! travels, so their stamps are 0 and the monitor's rules record nothing).

pub mod closed_loop;
pub mod reference;

pub use closed_loop::{Flight, MemoryError, fly_lockstep};
pub use reference::ReferenceCache;
