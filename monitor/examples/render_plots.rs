use std::path::Path;

use monitor::plot::*;

fn main() -> Result<()> {
    let d = Path::new("/tmp/plotdata");
    let img = Path::new("/work/main/docs/img");
    let lin = std::env::var("LIN").unwrap_or("rt".into());
    let qp = std::env::var("QP").unwrap_or("rtqp".into());
    let nominal = read_trajectory(&d.join("nominal/trajectory.csv"))?;
    let unguided = read_trajectory(&d.join("unguided/trajectory.csv"))?;
    let guided = read_trajectory(&d.join("guided/trajectory.csv"))?;
    let reference = read_reference(&d.join("guided/reference.json"))?;
    trajectory_svg(
        &img.join("trajectory_kT090.svg"),
        &[
            ("nominal (kT = 1.00, unguided)", &nominal),
            ("unguided (kT = 0.90)", &unguided),
            ("guided, linear PMPC (kT = 0.90)", &guided),
        ],
        Some(reference.tf_s),
        "Guided vs unguided trajectory, kT = 0.90",
    )?;
    convergence_svg(
        &img.join("convergence.svg"),
        &reference,
        "Nominal reference: convergence from a zero control guess (N = 10)",
    )?;
    let h = |run: &str, name: &str| d.join(run).join("hist").join(format!("{name}.hgrm"));
    let (a, b, c, e) = (
        h(&lin, "compute"),
        h(&qp, "compute"),
        h(&lin, "end_to_end"),
        h(&qp, "end_to_end"),
    );
    latency_svg(
        &img.join("latency.svg"),
        &[
            ("compute linear", &a),
            ("compute qp", &b),
            ("end-to-end linear", &c),
            ("end-to-end qp", &e),
        ],
        "Guidance latency, real time, kT = 0.90",
    )?;
    let sl = read_slack(&d.join(&lin).join("ticks.csv"))?;
    let sq = read_slack(&d.join(&qp).join("ticks.csv"))?;
    slack_histogram_svg(
        &img.join("slack.svg"),
        &[("linear", &sl), ("qp", &sq)],
        "Deadline slack of due ticks, real time, kT = 0.90",
    )?;
    Ok(())
}
