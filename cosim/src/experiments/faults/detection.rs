//! Fault detection over the fault section: how long after the fault the guidance declared
//! it on the faulty axis (`guidance.json` `actuator_faults`), what it declared on the other
//! axis, and how many cycles fell back, per fault kind and guided mode.

use std::fmt::Write as _;

use shared_types::records::DetectedFaultRecord;

use super::{FaultCase, FaultFlown, KINDS};

/// The detection delay on the faulty axis: its first detection's time less the fault time,
/// s, to the microsecond (both times sit on the tick grid; the rest is the subtraction's
/// rounding); `None`: not detected.
pub fn delay_s(case: &FaultCase, detected: &[DetectedFaultRecord]) -> Option<f64> {
    detected
        .iter()
        .find(|d| d.axis == case.axis)
        .map(|d| ((d.detected_at_s - case.t_s) * 1e6).round() / 1e6)
}

/// Detections on the axis the fault is not on (healthy, or a loss of effectiveness in a
/// combined fault: no lock, float or hard-over there to detect).
pub fn other_axis(case: &FaultCase, detected: &[DetectedFaultRecord]) -> usize {
    detected.iter().filter(|d| d.axis != case.axis).count()
}

/// The median of `v` (sorted in place; the mean of the two middle values of an even count).
fn median(v: &mut [f64]) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some(0.5 * (v[n / 2 - 1] + v[n / 2])),
    }
}

/// The printed summary: for each fault kind and PMPC mode (PEG detects nothing), over every
/// flight of the section (every axis, time and perturbation), the faults detected on their
/// axis, the median and largest delay, the detections on the other axis and the fallbacks
/// (median, largest, total).
pub fn summary(flown: &[FaultFlown]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Fault detection per kind (delay = detected on the faulty axis - fault time; other axis = detections on the axis without the fault; fallbacks from guidance.json):"
    );
    for (kind, _) in KINDS {
        for mode in ["linear", "qp"] {
            let of: Vec<&FaultFlown> = flown
                .iter()
                .filter(|f| f.case.kind == kind && f.mode == mode)
                .collect();
            if of.is_empty() {
                continue;
            }
            let mut delays: Vec<f64> = of
                .iter()
                .filter_map(|f| delay_s(f.case, &f.detected))
                .collect();
            let detected = delays.len();
            let max_delay = delays.iter().copied().reduce(f64::max);
            let median_delay = median(&mut delays);
            let others: usize = of.iter().map(|f| other_axis(f.case, &f.detected)).sum();
            let mut fallbacks: Vec<f64> = of
                .iter()
                .filter_map(|f| f.fallbacks)
                .map(|n| n as f64)
                .collect();
            let total: f64 = fallbacks.iter().sum();
            let max_fallbacks = fallbacks.iter().copied().reduce(f64::max);
            let median_fallbacks = median(&mut fallbacks);
            let secs = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.2} s"));
            let count = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x}"));
            let _ = writeln!(
                s,
                "  {kind:<11} {mode:<6} detected {detected:>3} of {:<3} delay median {:>7} max {:>7}; other axis {others:>2}; fallbacks median {:>5} max {:>4} total {total}",
                of.len(),
                secs(median_delay),
                secs(max_delay),
                count(median_fallbacks),
                count(max_fallbacks),
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(axis: &str, t: f64) -> DetectedFaultRecord {
        DetectedFaultRecord {
            axis: axis.to_string(),
            detected_at_s: t,
            model: "held".to_string(),
            angle_deg: 0.0,
        }
    }

    #[test]
    fn the_delay_is_the_faulty_axis_first_detection_after_the_fault() {
        let case = &super::super::fault_cases(false)[0];
        assert_eq!(case.axis, "alpha");
        let d = [record("beta", 10.2), record("alpha", 10.75)];
        assert_eq!(delay_s(case, &d), Some(0.75));
        assert_eq!(other_axis(case, &d), 1);
        assert_eq!(delay_s(case, &d[..1]), None);
    }

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
    }
}
