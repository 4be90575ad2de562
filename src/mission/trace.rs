//! The flight at the control rate, as rows and as CSV.

use fruitcount_sim::flight::FlightLog;

/// The columns of [`trace_rows`].
pub const TRACE_COLUMNS: [&str; 14] = [
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "ref_x_m",
    "ref_y_m",
    "ref_z_m",
    "ref_yaw_rad",
];

/// The flight trace at the control rate (50 Hz), one row per tick: time; true position;
/// roll, pitch, yaw (radians); velocity; the reference position and heading being tracked.
pub fn trace_rows(log: &FlightLog) -> Vec<[f64; 14]> {
    log.trace
        .iter()
        .map(|r| {
            let p = r.state.pose();
            let v = r.state.velocity;
            [
                r.state.t_s,
                p.position.x,
                p.position.y,
                p.position.z,
                p.roll,
                p.pitch,
                p.yaw,
                v.x,
                v.y,
                v.z,
                r.reference.x,
                r.reference.y,
                r.reference.z,
                r.reference_yaw,
            ]
        })
        .collect()
}

/// The flight trace as CSV ([`trace_rows`] under a [`TRACE_COLUMNS`] header).
pub fn trace_csv(log: &FlightLog) -> String {
    use std::fmt::Write;
    let mut s = TRACE_COLUMNS.join(",");
    s.push('\n');
    // Time to the millisecond, positions and speeds to 0.1 mm(/s), angles to 10 µrad.
    let digits = [3, 4, 4, 4, 5, 5, 5, 4, 4, 4, 4, 4, 4, 5];
    for row in trace_rows(log) {
        for (k, (x, d)) in row.iter().zip(digits).enumerate() {
            let sep = if k == 0 { "" } else { "," };
            let _ = write!(s, "{sep}{x:.d$}");
        }
        s.push('\n');
    }
    s
}
