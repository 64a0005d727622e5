//! Types and models shared by the plant, guidance and monitor processes.
//!
//! Without features this crate is pure: physical constants, the vehicle, the actuator model
//! ([`actuator`]), the scenario configuration, the equations of motion with their Jacobians,
//! and the message types as plain `#[repr(C)]` structs. The `ipc` feature adds what only processes need: the iceoryx2
//! service helpers ([`service`]), the waits ([`wait`]), the command line ([`cli`]), signal
//! handling ([`stop`]), `CLOCK_MONOTONIC` ([`clock`]), and the messages' `ZeroCopySend`
//! derive. The libraries of `plant`, `guidance` and `monitor` use the crate without it; their
//! `process` features turn it on.

/// Declares a struct with the six terminal quantities at the place its body says
/// `..terminal,` (`h_m, lon_deg, lat_deg, v_mps, gamma_deg, chi_deg`, in report units: m,
/// deg, m/s) or `..terminal_errors,` (their signed errors `dh_m, dlon_deg, dlat_deg, dV_mps,
/// dgamma_deg, dchi_deg`), between the fields written before and after it; a `..terminal`
/// struct also gets `terminal_fields()`, its six `(key, value)`. Its one table owns
/// the quantities' names, order, units and docs. They are plain fields, not a
/// `serde(flatten)`ed struct, so the `csv` crate and `deny_unknown_fields` see them as any
/// other field.
macro_rules! terminal_struct {
    (
        $(#[$m:meta])*
        pub struct $name:ident {
            $($(#[$lm:meta])* pub $lead:ident: $lty:ty,)*
            ..$set:ident,
            $($(#[$tm:meta])* pub $trail:ident: $tty:ty,)*
        }
    ) => {
        terminal_struct!(@emit $set [
            // field, its error's field, quantity, unit
            (h_m, dh_m, "Altitude", "m"),
            (lon_deg, dlon_deg, "Longitude", "deg"),
            (lat_deg, dlat_deg, "Latitude", "deg"),
            (v_mps, dV_mps, "Speed", "m/s"),
            (gamma_deg, dgamma_deg, "Flight-path angle", "deg"),
            (chi_deg, dchi_deg, "Heading", "deg"),
        ]
        { $(#[$m])* } $name
        { $($(#[$lm])* pub $lead: $lty,)* }
        { $($(#[$tm])* pub $trail: $tty,)* });
    };
    (@emit terminal [$(($f:ident, $e:ident, $what:literal, $unit:literal),)*]
     { $($m:tt)* } $name:ident { $($lead:tt)* } { $($trail:tt)* }) => {
        $($m)*
        pub struct $name {
            $($lead)*
            $(#[doc = concat!($what, ", ", $unit, ".")] pub $f: f64,)*
            $($trail)*
        }

        impl $name {
            /// The six terminal fields as `(key, value)`, in declaration order.
            pub fn terminal_fields(&self) -> [(&'static str, f64); 6] {
                [$((stringify!($f), self.$f)),*]
            }
        }
    };
    (@emit terminal_errors [$(($f:ident, $e:ident, $what:literal, $unit:literal),)*]
     { $($m:tt)* } $name:ident { $($lead:tt)* } { $($trail:tt)* }) => {
        $($m)*
        #[allow(non_snake_case)]
        pub struct $name {
            $($lead)*
            $(#[doc = concat!($what, " error, ", $unit, ".")] pub $e: f64,)*
            $($trail)*
        }
    };
}

pub mod actuator;
#[cfg(feature = "ipc")]
pub mod cli;
pub mod clock;
pub mod constants;
pub mod dynamics;
pub mod interp;
pub mod messages;
pub mod records;
pub mod rk4;
pub mod scenario;
#[cfg(feature = "ipc")]
pub mod service;
pub mod state;
#[cfg(feature = "ipc")]
pub mod stop;
pub mod utc;
pub mod vehicle;
pub mod verdict;
#[cfg(feature = "ipc")]
pub mod wait;
#[cfg(feature = "ipc")]
pub mod worker;
