//! The time series of a run as CSV: one row per control sample, each value in Rust's shortest
//! round-trip form, for `sim --csv` and the plant process's `--csv`.

use attitude_closed_loop::metrics::Sample;
use std::io::{self, Write};

/// Writes the time series as CSV: a header, then one row per control sample, each value in
/// Rust's shortest round-trip form so that a reader recovers the exact f64. Columns the
/// controller did not report are left empty.
pub struct CsvWriter<W: Write> {
    out: W,
}

/// The columns of each axis from the plant's own truth.
const CSV_TRUTH_COLUMNS: [&str; 6] = ["psi1", "psi2", "x1", "x2", "lambda1", "U"];

/// How the columns from the controller's diagnostics are named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiagnosticsColumns {
    /// By the paper's symbols (`sim`: our own controller, in the same process).
    Paper,
    /// As what the controller reported (the plant process: any controller): `reported_u_bar`,
    /// `d_from_reported` (the plant's acceleration less the model with the reported u and Ξ̂),
    /// `reported_d_hat`, `reported_H1`, …
    Reported,
}

impl DiagnosticsColumns {
    /// The names of the columns from the diagnostics, per axis.
    fn names(self) -> [&'static str; 9] {
        match self {
            DiagnosticsColumns::Paper => ["u_bar", "d", "d_hat", "H1", "H2", "h1", "h2", "xi_hat1", "xi_hat2"],
            DiagnosticsColumns::Reported => [
                "reported_u_bar",
                "d_from_reported",
                "reported_d_hat",
                "reported_H1",
                "reported_H2",
                "reported_h1",
                "reported_h2",
                "reported_xi_hat1",
                "reported_xi_hat2",
            ],
        }
    }
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header line, naming the diagnostics' columns by the paper's symbols, and
    /// returns the writer.
    pub fn new(out: W) -> io::Result<CsvWriter<W>> {
        CsvWriter::with_columns(out, DiagnosticsColumns::Paper)
    }

    /// Writes the header line, naming the diagnostics' columns as `columns` says, and returns
    /// the writer.
    pub fn with_columns(mut out: W, columns: DiagnosticsColumns) -> io::Result<CsvWriter<W>> {
        write!(out, "t")?;
        for axis in attitude_model::AXES {
            for column in CSV_TRUTH_COLUMNS.into_iter().chain(columns.names()) {
                write!(out, ",{}_{}", axis.name(), column)?;
            }
        }
        writeln!(out)?;
        Ok(CsvWriter { out })
    }

    /// Appends one sample as a row.
    pub fn write(&mut self, sample: &Sample) -> io::Result<()> {
        write!(self.out, "{}", sample.t)?;
        for (i, a) in sample.axes.iter().enumerate() {
            for v in [a.reference[0], a.reference[1], a.angle, a.rate, a.tracking_error, a.torque] {
                write!(self.out, ",{v}")?;
            }
            match (sample.reported, sample.lumped_disturbance(i)) {
                (Some(reported), Some(d)) => {
                    let c = &reported[i];
                    for v in [c.robust_input, d, c.disturbance_estimate, c.h[0], c.h[1], c.h1, c.h2, c.xi_hat[0], c.xi_hat[1]] {
                        write!(self.out, ",{v}")?;
                    }
                }
                _ => write!(self.out, ",,,,,,,,,")?,
            }
        }
        writeln!(self.out)
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// The columns of the quadrotor's log (quadrotor-model.md §5), before the IMU's.
pub const QUADROTOR_COLUMNS: [&str; 26] = [
    "k", "t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "p", "q", "r", "w1", "w2", "w3", "w4", "c1", "c2",
    "c3", "c4",
];
/// The IMU's columns, after [`QUADROTOR_COLUMNS`] when the IMU is on.
pub const IMU_COLUMNS: [&str; 6] = ["gx", "gy", "gz", "ax", "ay", "az"];

/// Writes the quadrotor's log as CSV: one row per sample, each value in Rust's shortest
/// round-trip form (the last sample's command is `NaN`).
pub struct QuadrotorCsv<W: Write> {
    out: W,
    imu: bool,
}

impl<W: Write> QuadrotorCsv<W> {
    /// Writes the header: [`QUADROTOR_COLUMNS`], and [`IMU_COLUMNS`] with `imu`.
    pub fn new(mut out: W, imu: bool) -> io::Result<QuadrotorCsv<W>> {
        let imu_columns: &[&str] = if imu { &IMU_COLUMNS } else { &[] };
        writeln!(out, "{}", QUADROTOR_COLUMNS.iter().chain(imu_columns).copied().collect::<Vec<_>>().join(","))?;
        Ok(QuadrotorCsv { out, imu })
    }

    /// Writes one row.
    pub fn write(&mut self, row: &attitude_plant::quadrotor::Row) -> io::Result<()> {
        use attitude_plant::quadrotor::{QUAT, RATE, ROTOR};
        write!(self.out, "{},{}", row.k, row.t)?;
        let values = row.state[..QUAT + 4].iter().chain(&row.euler).chain(&row.state[RATE..ROTOR + 4]).chain(&row.command);
        for v in values {
            write!(self.out, ",{v}")?;
        }
        if self.imu {
            let imu = row.imu.map_or([f64::NAN; 6], |s| [s.gyro[0], s.gyro[1], s.gyro[2], s.accel[0], s.accel[1], s.accel[2]]);
            for v in imu {
                write!(self.out, ",{v}")?;
            }
        }
        writeln!(self.out)
    }

    /// Flushes the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// The columns of a closed-loop quadrotor run: the truth, the command applied, the scenario's
/// reference (and ψ1 of the attitude reference model in `attitude`), then what the flight
/// stack reported (its λ1, its commands, its mixer, the attitude it ran on).
pub const FLIGHT_COLUMNS: [&str; 47] = [
    "k",
    "t",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "roll",
    "pitch",
    "yaw",
    "p",
    "q",
    "r",
    "w1",
    "w2",
    "w3",
    "w4",
    "c1",
    "c2",
    "c3",
    "c4",
    "x_ref",
    "y_ref",
    "z_ref",
    "yaw_ref",
    "psi_roll",
    "psi_pitch",
    "psi_yaw",
    "reported_lambda1_roll",
    "reported_lambda1_pitch",
    "reported_lambda1_yaw",
    "reported_roll_cmd",
    "reported_pitch_cmd",
    "reported_yaw_cmd",
    "reported_thrust",
    "reported_gave_roll_pitch",
    "reported_gave_yaw",
    "reported_gave_collective",
    "reported_rotor1_at_limit",
    "reported_rotor2_at_limit",
    "reported_rotor3_at_limit",
    "reported_rotor4_at_limit",
    "reported_roll_est",
    "reported_pitch_est",
    "reported_yaw_est",
    "error",
];

/// Writes a closed-loop quadrotor run as CSV: [`FLIGHT_COLUMNS`], one row per sample, each
/// value in shortest round-trip form; columns the scenario or the controller did not give are
/// empty, flags are 0 or 1, and `error` is ‖ξ − ξ_ref‖ [m].
pub struct FlightCsv<W: Write> {
    out: W,
}

impl<W: Write> FlightCsv<W> {
    /// Writes the header.
    pub fn new(mut out: W) -> io::Result<FlightCsv<W>> {
        writeln!(out, "{}", FLIGHT_COLUMNS.join(","))?;
        Ok(FlightCsv { out })
    }

    /// Writes one sample.
    pub fn write(&mut self, s: &attitude_closed_loop::quadrotor::QuadSample) -> io::Result<()> {
        write!(self.out, "{},{}", s.k, s.t)?;
        let sp = &s.reference.setpoint;
        let truth = s.position.iter().chain(&s.velocity).chain(&s.euler).chain(&s.rates).chain(&s.rotors).chain(&s.command);
        for v in truth.chain(&sp.position).chain([&sp.yaw]) {
            write!(self.out, ",{v}")?;
        }
        match s.psi {
            Some(psi) => write!(self.out, ",{},{},{}", psi[0], psi[1], psi[2])?,
            None => write!(self.out, ",,,")?,
        }
        match s.reported {
            Some(d) => {
                for v in d.lambda1.iter().chain(&d.attitude).chain([&d.thrust]) {
                    write!(self.out, ",{v}")?;
                }
                let m = d.mixer;
                for flag in [m.roll_pitch, m.yaw, m.collective].iter().chain(&m.rotors) {
                    write!(self.out, ",{}", u8::from(*flag))?;
                }
                for v in &d.estimate {
                    write!(self.out, ",{v}")?;
                }
            }
            None => write!(self.out, ",,,,,,,,,,,,,,,,,")?,
        }
        let error = (0..3).map(|i| (s.position[i] - sp.position[i]).powi(2)).sum::<f64>().sqrt();
        writeln!(self.out, ",{error}")
    }

    /// Flushes the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}
