//! The enums a message carries as a `u8` code, with their names on the command line and in files.

use super::*;

/// Declares an enum carried as a `u8` on the wire: `#[repr(u8)]`, its wire codes the declaration
/// order from 0, its lower-case names (serde, logs, configuration files), `ALL`, `as_u8`,
/// `from_u8` (rejecting an unknown code as [`RejectReason::InvalidCode`] in field `$field`),
/// `name`, `From<$ty> for u8`, `TryFrom<u8>`, `Display` and `FromStr`.
macro_rules! u8_enum {
    (
        $(#[$m:meta])*
        pub enum $ty:ident: $field:literal {
            $($(#[$vm:meta])* $variant:ident => $name:literal,)+
        }
    ) => {
        $(#[$m])*
        #[repr(u8)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum $ty {
            $($(#[$vm])* $variant,)+
        }

        impl $ty {
            /// All variants, in wire-code order.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The wire code.
            pub const fn as_u8(self) -> u8 {
                self as u8
            }

            /// Decodes a wire code.
            pub fn from_u8(value: u8) -> Result<Self, RejectReason> {
                $(if value == $ty::$variant as u8 {
                    return Ok($ty::$variant);
                })+
                Err(RejectReason::InvalidCode { field: $field, value })
            }

            /// Lower-case name, as used in logs and configuration files.
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl From<$ty> for u8 {
            fn from(value: $ty) -> u8 {
                value as u8
            }
        }

        impl TryFrom<u8> for $ty {
            type Error = RejectReason;
            fn try_from(value: u8) -> Result<Self, RejectReason> {
                $ty::from_u8(value)
            }
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $ty {
            type Err = UnknownName;
            fn from_str(s: &str) -> Result<Self, UnknownName> {
                $ty::ALL
                    .iter()
                    .copied()
                    .find(|v| v.name() == s)
                    .ok_or_else(|| {
                        let names: Vec<&str> = $ty::ALL.iter().map(|v| v.name()).collect();
                        UnknownName {
                            field: $field,
                            given: s.to_owned(),
                            names: names.join(", "),
                        }
                    })
            }
        }
    };
}

/// A name that none of a coded field's values has.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {field} `{given}`, expected one of: {names}")]
pub struct UnknownName {
    /// The field (`mode`, `status`, ...).
    pub field: &'static str,
    /// The name as given.
    pub given: String,
    /// The names the field takes, comma-separated.
    pub names: String,
}

/// A `--mode` flag that names no guidance mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("allowed linear, qp, peg or unguided")]
pub struct BadModeFlag;

u8_enum! {
    /// Guidance law that produced a [`GuidanceCommand`] (`GuidanceCommand::mode`).
    pub enum GuidanceMode: "mode" {
        /// Open loop: the nominal profile is flown without corrections.
        Unguided => "unguided",
        /// Linearised correction solved as a linear system.
        Linear => "linear",
        /// Linearised correction solved as a quadratic program.
        Qp => "qp",
        /// Powered explicit guidance (UPFG's linear-tangent steering), the baseline law.
        Peg => "peg",
    }
}

impl GuidanceMode {
    /// Parses a `--mode` flag's value (one parser for every command line).
    pub fn parse_flag(s: &str) -> Result<GuidanceMode, BadModeFlag> {
        s.parse().map_err(|_| BadModeFlag)
    }
}

u8_enum! {
    /// Outcome of one guidance cycle (`GuidanceCommand::status`, `CycleReport::status`).
    pub enum CycleStatus: "status" {
        /// The profile was corrected in this cycle.
        Corrected => "corrected",
        /// The predicted miss was inside the tolerance gate; the profile was kept.
        GateSkip => "gate_skip",
        /// The solver failed; the previous profile was kept (see [`FallbackReason`]).
        Fallback => "fallback",
        /// The first profile of the run.
        Initial => "initial",
        /// Too close to cut-off to correct; the profile was kept.
        Coast => "coast",
    }
}

u8_enum! {
    /// Why a guidance cycle fell back to the previous profile (`CycleReport::fallback_reason`).
    pub enum FallbackReason: "fallback_reason" {
        /// No fallback happened.
        None => "none",
        /// The linear system / sensitivity matrix was singular.
        Singular => "singular",
        /// The QP solver returned a non-success status.
        SolverStatus => "solver_status",
        /// The solve exceeded its time limit.
        TimeLimit => "time_limit",
        /// The corrected profile predicted a larger miss than the previous one.
        MissGrew => "miss_grew",
        /// A prediction or the solution contained NaN or infinity.
        NonFinite => "non_finite",
    }
}

u8_enum! {
    /// Whether the plant met the deadline of the command due in a tick (`TickReport::deadline`).
    pub enum DeadlineOutcome: "deadline" {
        /// No command was due in this tick.
        NotDue => "not_due",
        /// The due command arrived before its deadline.
        Met => "met",
        /// The due command arrived late or not at all.
        Missed => "missed",
    }
}
