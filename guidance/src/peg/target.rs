//! What PEG aims at: cut-off radius, speed and flight-path angle in the target orbit plane
//! (UPFG's standard ascent target; the downrange position is free).

use nalgebra::Vector3;
use shared_types::dynamics::to_cartesian;
use shared_types::state::{GAMMA, R, State, V};

/// What a UPFG pass needs of its target.
pub trait Aim {
    /// The desired cut-off position and velocity for a predicted cut-off position `rp`.
    fn desired(&self, rp: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>);

    /// The free (downrange) axis at the desired cut-off position `rd`, a unit vector; `None`
    /// where it is undefined.
    fn downrange(&self, rd: &Vector3<f64>) -> Option<Vector3<f64>>;
}

/// The cut-off conditions of the burn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PegTarget {
    /// Cut-off radius, m.
    pub radius_m: f64,
    /// Cut-off speed, m/s.
    pub speed_mps: f64,
    /// Cut-off flight-path angle, rad.
    pub gamma_rad: f64,
    /// UPFG's `iy`: minus the unit normal of the target orbit plane (`-(r x v)/|r x v|`),
    /// so that `ix = rd / |rd|`, `iz = ix x iy` is the downrange horizontal.
    pub iy: Vector3<f64>,
}

impl PegTarget {
    /// The radius, speed and flight-path angle of `target`, and its orbit plane (the plane
    /// of its inertial position and velocity: the Earth does not rotate in this model).
    pub fn from_state(target: &State) -> PegTarget {
        let (r, v) = to_cartesian(target);
        PegTarget {
            radius_m: target[R],
            speed_mps: target[V],
            gamma_rad: target[GAMMA],
            iy: -r.cross(&v).normalize(),
        }
    }

    /// The angle between the orbit plane of `(r, v)` and the target plane, rad.
    pub fn plane_miss_rad(&self, r: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
        let n = r.cross(v).normalize();
        // The angle between n and -iy, by atan2 (accurate for small angles).
        let target_n = -self.iy;
        n.cross(&target_n).norm().atan2(n.dot(&target_n))
    }
}

impl Aim for PegTarget {
    /// UPFG block 6: `rp` projected into the plane and stretched to the target radius, the
    /// velocity at the target speed and flight-path angle in the plane.
    fn desired(&self, rp: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let in_plane = rp - self.iy * rp.dot(&self.iy);
        let ix = in_plane.normalize();
        let iz = ix.cross(&self.iy);
        let (sg, cg) = self.gamma_rad.sin_cos();
        (ix * self.radius_m, (ix * sg + iz * cg) * self.speed_mps)
    }

    /// `unit(rd x iy)`: the horizontal in the plane, along the motion.
    fn downrange(&self, rd: &Vector3<f64>) -> Option<Vector3<f64>> {
        rd.cross(&self.iy).try_normalize(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::dynamics::from_cartesian;
    use shared_types::scenario::NOMINAL_INITIAL;

    #[test]
    fn the_desired_state_has_the_target_radius_speed_angle_and_plane() {
        let x = NOMINAL_INITIAL.to_state();
        let t = PegTarget::from_state(&x);
        let (r, v) = to_cartesian(&x);
        // Any predicted position near the plane: the desired state is on the target values.
        let rp = r * 1.01 + v * 40.0 + t.iy * 3000.0;
        let (rd, vd) = t.desired(&rp);
        let s = from_cartesian(&rd, &vd, 1.0);
        assert!((s[R] - t.radius_m).abs() < 1e-6);
        assert!((s[V] - t.speed_mps).abs() < 1e-9);
        assert!((s[GAMMA] - t.gamma_rad).abs() < 1e-12);
        assert!(t.plane_miss_rad(&rd, &vd) < 1e-12);
        // The state itself is in its own plane; its velocity turned about the radius by
        // 0.1 deg turns the plane's normal by exactly that.
        assert!(t.plane_miss_rad(&r, &v) < 1e-12);
        let turned = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(r),
            0.1_f64.to_radians(),
        ) * v;
        let miss = t.plane_miss_rad(&r, &turned).to_degrees();
        assert!((miss - 0.1).abs() < 1e-9, "{miss}");
    }
}
