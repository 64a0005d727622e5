//! The thrust integrals of a constant-thrust burn (UPFG block 4, Brand, Brown and Higgins
//! 1973, single stage, constant-thrust mode).

/// The integrals of the thrust acceleration `a(t) = ve / (tau - t)` over a burn of `tb`
/// seconds from now (`t` measured from now):
///
/// * `L = ∫ a dt` (velocity gained, the rocket equation `ve ln(tau / (tau - tb))`),
/// * `J = ∫ a t dt`, `S = ∫ a (tb - t) dt` (= `∫∫ a`),
/// * `Q = ∫ a t (tb - t) dt` (= `∫∫ a t`), `P = ∫ a t² (tb - t) dt` (= `∫∫ a t²`),
/// * `H = ∫ a t² dt`.
///
/// `J / L` is the time after now at which the steering's `lambda` applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustIntegrals {
    /// Burn time the integrals cover, s.
    pub tb_s: f64,
    /// `∫ a dt`, m/s.
    pub l: f64,
    /// `∫ a t dt`, m.
    pub j: f64,
    /// `∫ a (tb - t) dt`, m.
    pub s: f64,
    /// `∫ a t (tb - t) dt`, m s.
    pub q: f64,
    /// `∫ a t² (tb - t) dt`, m s².
    pub p: f64,
    /// `∫ a t² dt`, m s.
    pub h: f64,
}

impl ThrustIntegrals {
    /// The integrals of a burn of `tb_s` with exhaust speed `ve_mps` and `tau_s = ve / a0`
    /// (the time the whole current mass would take to burn), in UPFG's closed forms:
    /// `L = ve ln(tau / (tau - tb))`, `J = L tau - ve tb`, `S = -J + L tb`,
    /// `Q = S tau - ve tb² / 2`, `P = Q tau - ve tb³ / 6`, `H = J tb - Q`.
    ///
    /// Requires `0 < tb_s < tau_s`; otherwise the logarithm is not finite and neither are
    /// the results (the caller checks).
    pub fn of_burn(ve_mps: f64, tau_s: f64, tb_s: f64) -> ThrustIntegrals {
        let l = ve_mps * (tau_s / (tau_s - tb_s)).ln();
        let j = l * tau_s - ve_mps * tb_s;
        let s = -j + l * tb_s;
        let q = s * tau_s - 0.5 * ve_mps * tb_s * tb_s;
        let p = q * tau_s - ve_mps * tb_s.powi(3) / 6.0;
        let h = j * tb_s - q;
        ThrustIntegrals {
            tb_s,
            l,
            j,
            s,
            q,
            p,
            h,
        }
    }

    /// The burn time that gains `l_mps` (the rocket equation inverted):
    /// `tb = tau (1 - exp(-L / ve))`.
    pub fn burn_time(ve_mps: f64, tau_s: f64, l_mps: f64) -> f64 {
        tau_s * (1.0 - (-l_mps / ve_mps).exp())
    }

    /// Whether every integral is finite and the burn has a turning point (`L`, `J` > 0).
    pub fn is_usable(&self) -> bool {
        [self.l, self.j, self.s, self.q, self.p, self.h]
            .iter()
            .all(|v| v.is_finite())
            && self.l > 0.0
            && self.j > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson quadrature of `f` over `[0, b]` with `n` (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, b: f64, n: usize) -> f64 {
        let h = b / n as f64;
        let mut sum = f(0.0) + f(b);
        for i in 1..n {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            sum += w * f(i as f64 * h);
        }
        sum * h / 3.0
    }

    #[test]
    fn closed_forms_match_quadrature_of_a_constant_thrust_burn() {
        // The mission's stage at kT = 0.9: ve = g0 Isp, a0 = 0.9 T / m0.
        let ve = 9.806_65 * 316.0;
        let a0 = 0.9 * 445_000.0 / 17_428.82;
        let tau = ve / a0;
        for tb in [3.0, 12.0, 51.0] {
            let k = ThrustIntegrals::of_burn(ve, tau, tb);
            let a = |t: f64| ve / (tau - t);
            let n = 2000;
            let cases = [
                ("L", k.l, simpson(a, tb, n)),
                ("J", k.j, simpson(|t| a(t) * t, tb, n)),
                ("S", k.s, simpson(|t| a(t) * (tb - t), tb, n)),
                ("Q", k.q, simpson(|t| a(t) * t * (tb - t), tb, n)),
                ("P", k.p, simpson(|t| a(t) * t * t * (tb - t), tb, n)),
                ("H", k.h, simpson(|t| a(t) * t * t, tb, n)),
            ];
            for (name, closed, quad) in cases {
                // The closed forms are differences of large terms: the shorter the burn the
                // fewer digits they keep (P of a 1 s burn only six), Simpson's rule here
                // about twelve.
                let rel = (closed - quad).abs() / quad.abs();
                assert!(
                    rel < 1e-7,
                    "{name} at tb {tb}: {closed} vs {quad} ({rel:e})"
                );
            }
            assert!(k.is_usable());
            // The rocket equation inverted gives the burn back.
            let back = ThrustIntegrals::burn_time(ve, tau, k.l);
            assert!((back - tb).abs() < 1e-9 * tb, "{back} vs {tb}");
        }
    }

    #[test]
    fn a_burn_past_the_whole_mass_is_not_usable() {
        let k = ThrustIntegrals::of_burn(3000.0, 100.0, 120.0);
        assert!(!k.is_usable());
    }
}
