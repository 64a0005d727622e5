//! The UTC calendar date and time of a Unix second, for run ids, default folder names and
//! report stamps: pure arithmetic (the caller reads the clock), no time-zone database.

/// A UTC date and time to the second.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Utc {
    /// Year (proleptic Gregorian).
    pub year: u64,
    /// Month, 1 to 12.
    pub month: u64,
    /// Day of the month, 1 to 31.
    pub day: u64,
    /// Hour, 0 to 23.
    pub hour: u64,
    /// Minute, 0 to 59.
    pub minute: u64,
    /// Second, 0 to 59.
    pub second: u64,
}

impl Utc {
    /// The date and time of `unix_s` seconds since 1970-01-01 00:00:00 UTC.
    pub fn from_unix(unix_s: u64) -> Utc {
        let (year, month, day) = civil_from_days(unix_s / 86_400);
        let secs = unix_s % 86_400;
        Utc {
            year,
            month,
            day,
            hour: secs / 3600,
            minute: secs / 60 % 60,
            second: secs % 60,
        }
    }

    /// `yyyymmdd-hhmmss` (run ids and folder names).
    pub fn compact(&self) -> String {
        format!(
            "{:04}{:02}{:02}-{:02}{:02}{:02}",
            self.year, self.month, self.day, self.hour, self.minute, self.second
        )
    }

    /// `yyyy-mm-dd hh:mm:ss UTC` (reports).
    pub fn readable(&self) -> String {
        format!(
            "{:04}-{:02}-{:02} {:02}:{:02}:{:02} UTC",
            self.year, self.month, self.day, self.hour, self.minute, self.second
        )
    }
}

/// The proleptic Gregorian date of `days` since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + u64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_across_leap_rules() {
        assert_eq!(Utc::from_unix(0).compact(), "19700101-000000");
        // 2024-02-29 23:59:59 (a leap day).
        assert_eq!(Utc::from_unix(1_709_251_199).compact(), "20240229-235959");
        // 2000-03-01 00:00:00 (2000 is a leap year: the day after Feb 29).
        assert_eq!(
            Utc::from_unix(951_868_800).readable(),
            "2000-03-01 00:00:00 UTC"
        );
        // 2100-12-31 12:34:56 (2100 is not a leap year).
        assert_eq!(
            Utc::from_unix(4_133_939_696).readable(),
            "2100-12-31 12:34:56 UTC"
        );
    }
}
