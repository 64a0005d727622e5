//! The checks every message's validator shares, and the accessors of its coded fields.

use super::*;

pub(super) fn check_run(expected: u64, got: u64) -> Result<(), RejectReason> {
    if expected == got {
        Ok(())
    } else {
        Err(RejectReason::WrongRun { expected, got })
    }
}

pub(super) fn check_finite(field: &'static str, values: &[f64]) -> Result<(), RejectReason> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RejectReason::NonFinite { field })
    }
}

/// Checks that each `(field, value)` flag is 0 or 1, in order.
pub(super) fn check_flags(flags: &[(&'static str, u8)]) -> Result<(), RejectReason> {
    match flags.iter().find(|&&(_, value)| value > 1) {
        None => Ok(()),
        Some(&(field, value)) => Err(RejectReason::InvalidCode { field, value }),
    }
}

/// Defines accessors decoding u8-coded fields: `field(&self) -> Result<Enum, RejectReason>`.
macro_rules! decoded_codes {
    ($($field:ident: $ty:ident),+) => {
        $(
            #[doc = concat!("Decoded [`", stringify!($ty), "`].")]
            pub fn $field(&self) -> Result<$ty, RejectReason> {
                $ty::from_u8(self.$field)
            }
        )+
    };
}
