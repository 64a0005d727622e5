//! A flown flight as the best-achievable solve reads it: the plant's true state and the
//! flown actuator angles of every tick (`trajectory.csv` of its run folder).

use shared_types::state::{Control, State, StateDeg};

/// Why a flight's trajectory cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FlightError {
    /// A column the solve needs is not in the header.
    #[error("trajectory.csv has no column `{0}`")]
    MissingColumn(&'static str),
    /// A cell is not a number.
    #[error("trajectory.csv line {line}: `{cell}` in column `{column}` is not a number")]
    BadCell {
        /// 1-based line.
        line: usize,
        /// The column.
        column: &'static str,
        /// The cell's text.
        cell: String,
    },
    /// No rows.
    #[error("trajectory.csv has no rows")]
    Empty,
    /// The ticks are not one after the other from 0.
    #[error("trajectory.csv line {line}: tick {tick} where {expected} was expected")]
    Gap {
        /// 1-based line.
        line: usize,
        /// The tick read.
        tick: u64,
        /// The tick expected.
        expected: u64,
    },
}

/// One tick of a flight: the state at its start and the actuator's positions then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlownTick {
    /// Time, s.
    pub t_s: f64,
    /// The plant's state (SI/rad).
    pub x: State,
    /// The flown angles `[alpha, beta]`, rad.
    pub u: Control,
}

/// A flown flight: its ticks from 0 to the cut-off (the last one is the cut-off state).
#[derive(Debug, Clone, PartialEq)]
pub struct FlownFlight {
    /// Tick `k` at index `k`.
    pub ticks: Vec<FlownTick>,
}

/// The columns read: tick, time, the state, the angles.
const COLUMNS: [&str; 11] = [
    "tick",
    "t_s",
    "h_m",
    "lon_deg",
    "lat_deg",
    "v_mps",
    "gamma_deg",
    "chi_deg",
    "m_kg",
    "alpha_deg",
    "beta_deg",
];

impl FlownFlight {
    /// Parses the text of a `trajectory.csv` (columns found by name).
    pub fn parse(text: &str) -> Result<FlownFlight, FlightError> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(str::trim)
            .collect();
        let col = |name: &'static str| {
            header
                .iter()
                .position(|h| *h == name)
                .ok_or(FlightError::MissingColumn(name))
        };
        let mut idx = [0usize; 11];
        for (i, name) in COLUMNS.into_iter().enumerate() {
            idx[i] = col(name)?;
        }
        let mut ticks = Vec::new();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let mut v = [0.0f64; 11];
            for (j, &c) in idx.iter().enumerate() {
                let cell = cells.get(c).copied().unwrap_or("");
                v[j] = cell.parse::<f64>().map_err(|_| FlightError::BadCell {
                    line: i + 2,
                    column: COLUMNS[j],
                    cell: cell.to_string(),
                })?;
            }
            let expected = ticks.len() as u64;
            if v[0] != expected as f64 {
                return Err(FlightError::Gap {
                    line: i + 2,
                    tick: v[0] as u64,
                    expected,
                });
            }
            let state = StateDeg {
                h_m: v[2],
                lon_deg: v[3],
                lat_deg: v[4],
                v_mps: v[5],
                gamma_deg: v[6],
                chi_deg: v[7],
                m_kg: v[8],
            };
            ticks.push(FlownTick {
                t_s: v[1],
                x: state.to_state(),
                u: Control::new(v[9].to_radians(), v[10].to_radians()),
            });
        }
        if ticks.is_empty() {
            return Err(FlightError::Empty);
        }
        Ok(FlownFlight { ticks })
    }

    /// The cut-off state (the last tick's).
    pub fn final_state(&self) -> State {
        self.ticks[self.ticks.len() - 1].x
    }

    /// The cut-off time, s.
    pub fn cutoff_s(&self) -> f64 {
        self.ticks[self.ticks.len() - 1].t_s
    }

    /// The flown angles at `t_s`, linear between ticks (held outside the flight).
    pub fn angles_at(&self, t_s: f64) -> Control {
        let n = self.ticks.len();
        let i = self.ticks.partition_point(|r| r.t_s <= t_s);
        if i == 0 {
            return self.ticks[0].u;
        }
        if i >= n {
            return self.ticks[n - 1].u;
        }
        let (a, b) = (&self.ticks[i - 1], &self.ticks[i]);
        let f = if b.t_s > a.t_s {
            (t_s - a.t_s) / (b.t_s - a.t_s)
        } else {
            0.0
        };
        a.u + (b.u - a.u) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trajectory_reads_by_column_name_and_angles_interpolate() {
        let text = "tick,t_s,h_m,lon_deg,lat_deg,v_mps,gamma_deg,chi_deg,m_kg,alpha_deg,beta_deg,last\n\
                    0,0,1,2,3,4,5,6,7,10,-2,0\n\
                    1,0.01,1,2,3,4,5,6,7,20,-4,1\n";
        let f = FlownFlight::parse(text).unwrap();
        assert_eq!(f.ticks.len(), 2);
        assert_eq!(f.ticks[1].x[3], 4.0);
        assert_eq!(f.ticks[1].x[0], shared_types::constants::R_EARTH_M + 1.0);
        assert!((f.ticks[0].x[1] - 2f64.to_radians()).abs() < 1e-15);
        let u = f.angles_at(0.005);
        assert!((u[0] - 15f64.to_radians()).abs() < 1e-12, "{u:?}");
        assert_eq!(f.cutoff_s(), 0.01);
        let gap = "tick,t_s,h_m,lon_deg,lat_deg,v_mps,gamma_deg,chi_deg,m_kg,alpha_deg,beta_deg\n\
                   1,0,1,2,3,4,5,6,7,10,-2\n";
        assert!(matches!(
            FlownFlight::parse(gap),
            Err(FlightError::Gap { expected: 0, .. })
        ));
        assert!(matches!(
            FlownFlight::parse("tick,t_s\n"),
            Err(FlightError::MissingColumn("h_m"))
        ));
    }
}
