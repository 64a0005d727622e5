//! The guidance's command: the control profile on its horizon, published every guidance cycle.

use super::*;

wire_message! {
    /// Guidance → plant, monitor: a control profile (service [`COMMAND`](crate::service::COMMAND)),
    /// published once per guidance cycle.
    ///
    /// The profile is `n_nodes` nodes `(node_t_s[i], node_u[i])`, `t0_s <= node_t_s[0] < ... <
    /// node_t_s[n-1] <= tf_s`; entries at index `>= n_nodes` are unused and should be 0.
    pub struct GuidanceCommand: "pmpc_cosim::GuidanceCommand::v1" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the guidance's command publisher, from 0.
        pub seq: u64,
        /// `tick` of the [`StateSample`] this command was computed from.
        pub answers_tick: u64,
        /// Horizon start (simulated time), s.
        pub t0_s: f64,
        /// Commanded engine cut-off time (simulated time), s.
        pub tf_s: f64,
        /// Node times (simulated time), s; the first `n_nodes` are used.
        pub node_t_s: [f64; MAX_NODES],
        /// Node controls `[alpha, beta]`, rad; the first `n_nodes` are used.
        pub node_u: [[f64; NU]; MAX_NODES],
        /// `stamp_published_ns` of the answered [`StateSample`] (copied), CLOCK_MONOTONIC ns.
        pub stamp_state_published_ns: u64,
        /// When the guidance received the answered state, CLOCK_MONOTONIC ns.
        pub stamp_state_received_ns: u64,
        /// When the guidance started computing this command, CLOCK_MONOTONIC ns.
        pub stamp_solve_start_ns: u64,
        /// When the guidance finished computing this command, CLOCK_MONOTONIC ns.
        pub stamp_solve_end_ns: u64,
        /// Immediately before this command was sent, CLOCK_MONOTONIC ns.
        pub stamp_published_ns: u64,
        /// Time spent predicting the terminal state, ns.
        pub predict_ns: u64,
        /// Time spent linearising (sensitivities), ns.
        pub linearize_ns: u64,
        /// Time spent in the linear / QP solver, ns.
        pub solve_ns: u64,
        /// Number of used nodes, `2..=MAX_NODES`.
        pub n_nodes: u32,
        /// [`GuidanceMode`] code.
        pub mode: u8,
        /// [`CycleStatus`] code.
        pub status: u8,
        /// Always 0.
        pub _reserved: [u8; 2],
    }
}

impl GuidanceCommand {
    /// An all-zero command (run id 0, no nodes: invalid).
    pub const fn zeroed() -> Self {
        GuidanceCommand {
            run_id: 0,
            seq: 0,
            answers_tick: 0,
            t0_s: 0.0,
            tf_s: 0.0,
            node_t_s: [0.0; MAX_NODES],
            node_u: [[0.0; NU]; MAX_NODES],
            stamp_state_published_ns: 0,
            stamp_state_received_ns: 0,
            stamp_solve_start_ns: 0,
            stamp_solve_end_ns: 0,
            stamp_published_ns: 0,
            predict_ns: 0,
            linearize_ns: 0,
            solve_ns: 0,
            n_nodes: 0,
            mode: 0,
            status: 0,
            _reserved: [0; 2],
        }
    }

    /// Number of used nodes, clamped to `MAX_NODES` (so slicing never panics).
    pub fn used_nodes(&self) -> usize {
        (self.n_nodes as usize).min(MAX_NODES)
    }

    /// The used node times, s.
    pub fn node_times(&self) -> &[f64] {
        &self.node_t_s[..self.used_nodes()]
    }

    /// The used node controls `[alpha, beta]`, rad.
    pub fn node_controls(&self) -> &[[f64; NU]] {
        &self.node_u[..self.used_nodes()]
    }

    /// Stores a profile: sets `t0_s`, `tf_s`, `n_nodes`, the used nodes, and zeroes the unused
    /// ones. Fails (leaving `self` unchanged) when the lengths differ or exceed `MAX_NODES`;
    /// the content itself is checked by [`GuidanceCommand::is_valid`].
    pub fn set_profile(
        &mut self,
        t0_s: f64,
        tf_s: f64,
        node_t_s: &[f64],
        node_u: &[[f64; NU]],
    ) -> Result<(), RejectReason> {
        let n = node_t_s.len();
        if n != node_u.len() || n > MAX_NODES {
            return Err(RejectReason::NodeCount {
                n: u32::try_from(n.max(node_u.len())).unwrap_or(u32::MAX),
            });
        }
        self.t0_s = t0_s;
        self.tf_s = tf_s;
        self.n_nodes = n as u32;
        self.node_t_s = [0.0; MAX_NODES];
        self.node_u = [[0.0; NU]; MAX_NODES];
        self.node_t_s[..n].copy_from_slice(node_t_s);
        self.node_u[..n].copy_from_slice(node_u);
        Ok(())
    }

    decoded_codes!(mode: GuidanceMode, status: CycleStatus);

    /// Checks the command before the plant may fly it: run id, known mode and status codes,
    /// `n_nodes` in `2..=MAX_NODES`, all used values finite, `t0_s < tf_s`, node times
    /// strictly increasing and inside `[t0_s, tf_s]` (with [`NODE_TIME_TOL_S`]).
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        self.mode()?;
        self.status()?;
        if !(2..=MAX_NODES as u32).contains(&self.n_nodes) {
            return Err(RejectReason::NodeCount { n: self.n_nodes });
        }
        check_finite("t0_s", &[self.t0_s])?;
        check_finite("tf_s", &[self.tf_s])?;
        if self.t0_s >= self.tf_s {
            return Err(RejectReason::Horizon {
                t0_s: self.t0_s,
                tf_s: self.tf_s,
            });
        }
        let times = self.node_times();
        check_finite("node_t_s", times)?;
        check_finite("node_u", self.node_controls().as_flattened())?;
        for (index, &t_s) in times.iter().enumerate() {
            if t_s < self.t0_s - NODE_TIME_TOL_S || t_s > self.tf_s + NODE_TIME_TOL_S {
                return Err(RejectReason::NodeOutsideHorizon {
                    index,
                    t_s,
                    t0_s: self.t0_s,
                    tf_s: self.tf_s,
                });
            }
            if index > 0 && t_s <= times[index - 1] {
                return Err(RejectReason::NodeOrder { index });
            }
        }
        Ok(())
    }
}
