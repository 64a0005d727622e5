//! How the batch commands print numbers: signed values with about four significant digits,
//! and the terminal errors as CSV cells.

use shared_types::state::TerminalErrors;

/// The seven signed terminal errors as CSV cells (h, lon, lat, V, gamma, chi, m), blank when
/// unknown.
pub fn error_cells(e: Option<TerminalErrors>) -> [String; 7] {
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    [
        opt(e.map(|e| e.dh_m)),
        opt(e.map(|e| e.dlon_deg)),
        opt(e.map(|e| e.dlat_deg)),
        opt(e.map(|e| e.dV_mps)),
        opt(e.map(|e| e.dgamma_deg)),
        opt(e.map(|e| e.dchi_deg)),
        opt(e.map(|e| e.dm_kg)),
    ]
}

/// A signed value with about four significant digits: fixed point from 0.01 to 1e6,
/// scientific otherwise.
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let a = x.abs();
    if (1e-2..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 5) as usize;
        format!("{x:+.decimals$}")
    } else {
        format!("{x:+.2e}")
    }
}

/// An optional value with [`sig`], `—` when missing.
pub fn sig_or_dash(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_string(), sig)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_keeps_four_digits_and_the_sign() {
        assert_eq!(sig(871.234), "+871.2");
        assert_eq!(sig(-0.60431), "-0.6043");
        assert_eq!(sig(0.047213), "+0.04721");
        assert_eq!(sig(4.2859e-6), "+4.29e-6");
        assert_eq!(sig(-13230.9), "-13231");
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig_or_dash(None), "—");
    }
}
