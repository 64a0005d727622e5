use super::*;

const RUN: u64 = 0x1234_5678_9abc_def0;

fn valid_state() -> StateSample {
    StateSample {
        run_id: RUN,
        seq: 3,
        tick: 3,
        t_s: 0.03,
        x: [6.378e6, 0.1, 0.2, 300.0, 1.5, 0.3, 30_000.0],
        engine_on: 1,
        ..StateSample::zeroed()
    }
}

fn valid_command(n: usize) -> GuidanceCommand {
    let mut c = GuidanceCommand {
        run_id: RUN,
        mode: GuidanceMode::Qp.as_u8(),
        status: CycleStatus::Corrected.as_u8(),
        ..GuidanceCommand::zeroed()
    };
    let (t0, tf) = (10.0, 130.0);
    let dt = (tf - t0) / (n - 1) as f64;
    let t: Vec<f64> = (0..n).map(|i| t0 + i as f64 * dt).collect();
    let u: Vec<[f64; 2]> = (0..n).map(|i| [0.01 * i as f64, -0.001]).collect();
    c.set_profile(t0, tf, &t, &u).unwrap();
    c
}

#[test]
fn state_valid() {
    assert_eq!(valid_state().is_valid(RUN), Ok(()));
}

#[test]
fn state_wrong_run() {
    assert_eq!(
        valid_state().is_valid(RUN + 1),
        Err(RejectReason::WrongRun {
            expected: RUN + 1,
            got: RUN
        })
    );
}

#[test]
fn state_nan_and_inf() {
    let mut s = valid_state();
    s.x[3] = f64::NAN;
    assert_eq!(s.is_valid(RUN), Err(RejectReason::NonFinite { field: "x" }));
    let mut s = valid_state();
    s.accel_sensed[1] = f64::INFINITY;
    assert_eq!(
        s.is_valid(RUN),
        Err(RejectReason::NonFinite {
            field: "accel_sensed"
        })
    );
    let mut s = valid_state();
    s.u_applied[0] = f64::NEG_INFINITY;
    assert!(matches!(
        s.is_valid(RUN),
        Err(RejectReason::NonFinite { field: "u_applied" })
    ));
    let mut s = valid_state();
    s.t_s = f64::NAN;
    assert!(s.is_valid(RUN).is_err());
}

#[test]
fn state_bad_flag() {
    let mut s = valid_state();
    s.last = 2;
    assert_eq!(
        s.is_valid(RUN),
        Err(RejectReason::InvalidCode {
            field: "last",
            value: 2
        })
    );
}

#[test]
fn zeroed_state_rejected_for_real_run() {
    assert!(StateSample::zeroed().is_valid(RUN).is_err());
}

#[test]
fn command_valid_min_and_max_nodes() {
    assert_eq!(valid_command(2).is_valid(RUN), Ok(()));
    assert_eq!(valid_command(MAX_NODES).is_valid(RUN), Ok(()));
    assert_eq!(valid_command(7).node_times().len(), 7);
}

#[test]
fn command_wrong_run() {
    assert!(matches!(
        valid_command(5).is_valid(7),
        Err(RejectReason::WrongRun { expected: 7, .. })
    ));
}

#[test]
fn command_empty_horizon() {
    for n in [0u32, 1] {
        let mut c = valid_command(5);
        c.n_nodes = n;
        assert_eq!(c.is_valid(RUN), Err(RejectReason::NodeCount { n }));
    }
    let mut c = valid_command(5);
    c.n_nodes = MAX_NODES as u32 + 1;
    assert!(matches!(
        c.is_valid(RUN),
        Err(RejectReason::NodeCount { .. })
    ));
    // Garbage node counts never make the accessors panic.
    c.n_nodes = u32::MAX;
    assert_eq!(c.node_times().len(), MAX_NODES);
    // t0 == tf is an empty horizon too.
    let mut c = valid_command(5);
    c.tf_s = c.t0_s;
    assert!(matches!(c.is_valid(RUN), Err(RejectReason::Horizon { .. })));
}

#[test]
fn command_reversed_horizon() {
    let mut c = valid_command(5);
    core::mem::swap(&mut c.t0_s, &mut c.tf_s);
    assert!(matches!(c.is_valid(RUN), Err(RejectReason::Horizon { .. })));
}

#[test]
fn command_nodes_not_increasing() {
    let mut c = valid_command(5);
    c.node_t_s[3] = c.node_t_s[2];
    assert_eq!(c.is_valid(RUN), Err(RejectReason::NodeOrder { index: 3 }));
    let mut c = valid_command(5);
    c.node_t_s.swap(1, 2);
    assert_eq!(c.is_valid(RUN), Err(RejectReason::NodeOrder { index: 2 }));
}

#[test]
fn command_node_outside_horizon() {
    let mut c = valid_command(5);
    c.node_t_s[4] = c.tf_s + 1.0;
    assert!(matches!(
        c.is_valid(RUN),
        Err(RejectReason::NodeOutsideHorizon { index: 4, .. })
    ));
    let mut c = valid_command(5);
    c.node_t_s[0] = c.t0_s - 1.0;
    assert!(matches!(
        c.is_valid(RUN),
        Err(RejectReason::NodeOutsideHorizon { index: 0, .. })
    ));
    // Rounding-size overshoot is tolerated.
    let mut c = valid_command(5);
    c.node_t_s[4] = c.tf_s + 1e-12;
    assert_eq!(c.is_valid(RUN), Ok(()));
}

#[test]
fn command_nan_anywhere_used() {
    let mut c = valid_command(5);
    c.node_u[2][1] = f64::NAN;
    assert_eq!(
        c.is_valid(RUN),
        Err(RejectReason::NonFinite { field: "node_u" })
    );
    let mut c = valid_command(5);
    c.node_t_s[1] = f64::NAN;
    assert_eq!(
        c.is_valid(RUN),
        Err(RejectReason::NonFinite { field: "node_t_s" })
    );
    let mut c = valid_command(5);
    c.tf_s = f64::NAN;
    assert_eq!(
        c.is_valid(RUN),
        Err(RejectReason::NonFinite { field: "tf_s" })
    );
    let mut c = valid_command(5);
    c.t0_s = f64::INFINITY;
    assert_eq!(
        c.is_valid(RUN),
        Err(RejectReason::NonFinite { field: "t0_s" })
    );
    // Unused slots are not inspected.
    let mut c = valid_command(5);
    c.node_u[10][0] = f64::NAN;
    c.node_t_s[10] = f64::NAN;
    assert_eq!(c.is_valid(RUN), Ok(()));
}

#[test]
fn command_bad_codes() {
    let mut c = valid_command(5);
    c.mode = 9;
    assert_eq!(
        c.is_valid(RUN),
        Err(RejectReason::InvalidCode {
            field: "mode",
            value: 9
        })
    );
    let mut c = valid_command(5);
    c.status = 5;
    assert!(matches!(
        c.is_valid(RUN),
        Err(RejectReason::InvalidCode {
            field: "status",
            ..
        })
    ));
}

#[test]
fn set_profile_rejects_bad_lengths() {
    let mut c = valid_command(5);
    let before = c;
    assert!(c.set_profile(0.0, 1.0, &[0.0, 1.0], &[[0.0; 2]]).is_err());
    assert!(
        c.set_profile(0.0, 1.0, &[0.0; MAX_NODES + 1], &[[0.0; 2]; MAX_NODES + 1])
            .is_err()
    );
    assert_eq!(c, before);
}

#[test]
fn reports_validate() {
    let t = TickReport {
        run_id: RUN,
        deadline: DeadlineOutcome::Missed.as_u8(),
        ..TickReport::zeroed()
    };
    assert_eq!(t.is_valid(RUN), Ok(()));
    assert!(TickReport { deadline: 3, ..t }.is_valid(RUN).is_err());
    assert!(t.is_valid(RUN ^ 1).is_err());

    let c = CycleReport {
        run_id: RUN,
        status: CycleStatus::Fallback.as_u8(),
        fallback_reason: FallbackReason::TimeLimit.as_u8(),
        kt_est: 1.0,
        ..CycleReport::zeroed()
    };
    assert_eq!(c.is_valid(RUN), Ok(()));
    let mut bad = c;
    bad.predicted_miss[0] = f64::NAN;
    assert!(bad.is_valid(RUN).is_err());
    assert!(
        CycleReport {
            fallback_reason: 6,
            ..c
        }
        .is_valid(RUN)
        .is_err()
    );
}

#[test]
fn enum_round_trips() {
    for &m in GuidanceMode::ALL {
        assert_eq!(GuidanceMode::try_from(u8::from(m)), Ok(m));
        assert_eq!(m.name().parse::<GuidanceMode>(), Ok(m));
    }
    for &s in CycleStatus::ALL {
        assert_eq!(CycleStatus::from_u8(s.as_u8()), Ok(s));
        assert_eq!(s.to_string().parse::<CycleStatus>(), Ok(s));
    }
    for &r in FallbackReason::ALL {
        assert_eq!(FallbackReason::from_u8(r.as_u8()), Ok(r));
    }
    for &d in DeadlineOutcome::ALL {
        assert_eq!(DeadlineOutcome::from_u8(d.as_u8()), Ok(d));
    }
    assert_eq!(GuidanceMode::Unguided as u8, 0);
    assert_eq!(GuidanceMode::Linear as u8, 1);
    assert_eq!(GuidanceMode::Qp as u8, 2);
    assert_eq!(CycleStatus::Coast as u8, 4);
    assert_eq!(FallbackReason::NonFinite as u8, 5);
    assert_eq!(DeadlineOutcome::Missed as u8, 2);
    assert!("fast".parse::<GuidanceMode>().is_err());
    assert!(GuidanceMode::from_u8(4).is_err());
}

#[cfg(feature = "ipc")]
#[test]
fn pinned_type_names() {
    use iceoryx2::prelude::ZeroCopySend;
    // SAFETY: `type_name` only returns the pinned name.
    let names = unsafe {
        [
            <StateSample as ZeroCopySend>::type_name(),
            <GuidanceCommand as ZeroCopySend>::type_name(),
            <TickReport as ZeroCopySend>::type_name(),
            <CycleReport as ZeroCopySend>::type_name(),
        ]
    };
    assert_eq!(
        names,
        [
            "pmpc_cosim::StateSample::v1",
            "pmpc_cosim::GuidanceCommand::v1",
            "pmpc_cosim::TickReport::v1",
            "pmpc_cosim::CycleReport::v2",
        ]
    );
}
