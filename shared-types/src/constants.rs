//! Physical constants and the reference scales of the scaled correction (docs/math.md §1-6.2).

/// Earth's gravitational parameter, m^3/s^2.
pub const MU_M3PS2: f64 = 3.986_004_418e14;
/// Spherical Earth radius, m.
pub const R_EARTH_M: f64 = 6_378_137.0;
/// Standard gravity used with the specific impulse, m/s^2.
pub const G0_MPS2: f64 = 9.806_65;
/// Length scale of the scaled correction: a component is "one unit" when it is an
/// equivalent 1 km miss.
pub const L_REF_M: f64 = 1000.0;
/// Time scale of the scaled correction: rates are equivalent misses after 10 s.
pub const T_REF_S: f64 = 10.0;
/// Mass scale of the scaled correction, kg.
pub const M_REF_KG: f64 = 1000.0;
