//! `identify`: a step-test record in, fitted models and a loop file out.

use super::output::{atomically, write_file};
use crate::error::{Error, Result};
use crate::plot::{Trace, response_figure};
use plotters::style::RGBColor;
use serde::Serialize;
use sim::identify::{Fit, Record, Structure, identify as fit_all};
use std::path::Path;

/// Largest record `identify` reads.
pub const MAX_RECORD_BYTES: u64 = 64 << 20;

/// A record as read: absolute `t`, `u`, `y` per row.
#[derive(Clone, Debug, PartialEq)]
pub struct RawRecord {
    /// Time (s) per row.
    pub t: Vec<f64>,
    /// Input per row.
    pub u: Vec<f64>,
    /// Output per row.
    pub y: Vec<f64>,
    /// Decimal places of the finest-written `t` (`None` when a time is
    /// written with an exponent): the record's time resolution.
    pub t_decimals: Option<usize>,
}

/// Decimal places of a number as written (`"0.100000000"`: 9); `None` for
/// one written with an exponent.
fn decimals(text: &str) -> Option<usize> {
    if text.contains(['e', 'E']) {
        return None;
    }
    Some(text.split_once('.').map_or(0, |(_, f)| f.len()))
}

impl RawRecord {
    /// The record's sample time: the mean step, rounded to the time
    /// resolution it is written in (`t` to 9 decimals in steps of 0.1
    /// gives 0.1, not 0.09999999999999999).
    pub fn sample_time(&self) -> f64 {
        let n = self.t.len();
        let mean = (self.t[n - 1] - self.t[0]) / (n - 1).max(1) as f64;
        match self.t_decimals {
            // Through its decimal text: the f64 nearest the rounded value.
            Some(d) if d <= 17 => format!("{mean:.d$}").parse().unwrap_or(mean),
            _ => mean,
        }
    }
}

/// Reads `t,u,y` rows (a header naming them first), checking every value:
/// finite numbers, `t` strictly increasing and evenly spaced.
///
/// # Errors
/// [`Error::Invalid`] naming the row and what is wrong, [`Error::Io`].
pub fn read_record(path: &Path) -> Result<RawRecord> {
    let bytes = super::read_capped(path, MAX_RECORD_BYTES, "a record")?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::invalid(format!("{} is not UTF-8 text", path.display())))?;
    parse_record(&text, path)
}

/// [`read_record`] on a file's text; `path` names it in errors.
///
/// # Errors
/// [`Error::Invalid`] naming the row and what is wrong.
pub fn parse_record(text: &str, path: &Path) -> Result<RawRecord> {
    let bad =
        |line: usize, why: String| Error::invalid(format!("{} line {line}: {why}", path.display()));
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
    let column = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            bad(
                1,
                format!("no column '{name}' (the header must name t, u and y)"),
            )
        })
    };
    let (ct, cu, cy) = (column("t")?, column("u")?, column("y")?);
    let mut record = RawRecord {
        t: Vec::new(),
        u: Vec::new(),
        y: Vec::new(),
        t_decimals: Some(0),
    };
    for (i, row) in reader.records().enumerate() {
        let line = i + 2;
        let row = row.map_err(|e| bad(line, e.to_string()))?;
        let value = |c: usize, name: &str| -> Result<f64> {
            let text = row.get(c).unwrap_or("");
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(
                    line,
                    format!("{name} = '{text}' is not a finite number"),
                )),
            }
        };
        let (t, u, y) = (value(ct, "t")?, value(cu, "u")?, value(cy, "y")?);
        record.t_decimals = record
            .t_decimals
            .zip(decimals(row.get(ct).unwrap_or("")))
            .map(|(a, b)| a.max(b));
        if let Some(&previous) = record.t.last()
            && t <= previous
        {
            return Err(bad(
                line,
                format!(
                    "t = {t} does not increase (the row before has {previous}): \
                     sort the record and drop duplicates"
                ),
            ));
        }
        record.t.push(t);
        record.u.push(u);
        record.y.push(y);
    }
    let n = record.t.len();
    if n < sim::identify::MIN_SAMPLES {
        return Err(Error::invalid(format!(
            "{}: {n} rows are too few to fit a model: give at least {}",
            path.display(),
            sim::identify::MIN_SAMPLES
        )));
    }
    let dt = (record.t[n - 1] - record.t[0]) / (n - 1) as f64;
    for (k, pair) in record.t.windows(2).enumerate() {
        if ((pair[1] - pair[0]) - dt).abs() > 1e-3 * dt {
            return Err(bad(
                k + 3,
                format!(
                    "t steps by {} where the record's sample time is {dt}: resample it evenly",
                    pair[1] - pair[0]
                ),
            ));
        }
    }
    Ok(record)
}

/// The settings of an identification.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IdentifyRequest {
    /// The input before the record; `None`: `u` of the first row when the
    /// record starts steady (`u₀ = u₁`), else 0 (a record that starts with
    /// its step, as `simulate --record` writes).
    pub u_rest: Option<f64>,
    /// `[loop] setpoint` of the written loop; `None`: the output's change at
    /// the end of the record (its largest change if it ends near rest).
    pub setpoint: Option<f64>,
    /// `[loop] u_limits`, in deviation from `u_rest`; `None`: ± twice the
    /// record's largest input change.
    pub u_limits: Option<[f64; 2]>,
    /// `[loop] samples`; `None`: left out, so that it is derived.
    pub samples: Option<u32>,
}

/// One fit as reported.
#[derive(Serialize, Clone, Debug)]
pub struct FitJson {
    /// `fopdt`, `sopdt`, `integrating`.
    pub kind: &'static str,
    /// Gain.
    pub gain: f64,
    /// Time constants (s).
    pub time_constants: Vec<f64>,
    /// Dead time (s).
    pub dead_time: f64,
    /// Normalised RMS error.
    pub nrmse: f64,
    /// Akaike's criterion.
    pub aic: f64,
    /// Relative standard errors of gain, time constants, dead time.
    pub relative_std_errors: Vec<f64>,
}

impl From<&Fit> for FitJson {
    fn from(f: &Fit) -> Self {
        Self {
            kind: f.structure.name(),
            gain: f.gain,
            time_constants: f.time_constants.clone(),
            dead_time: f.dead_time,
            nrmse: f.nrmse,
            aic: f.aic,
            relative_std_errors: f.relative_std_errors.clone(),
        }
    }
}

/// What `identify` reports.
#[derive(Serialize, Clone, Debug)]
pub struct IdentifyReport {
    /// Rows read.
    pub samples: usize,
    /// The record's sample time (s).
    pub sample_time: f64,
    /// The rest the deviations are taken from.
    pub u_rest: f64,
    /// `y` of the first row.
    pub y_rest: f64,
    /// Every fit, best first.
    pub fits: Vec<FitJson>,
    /// The loop file written for the best.
    pub loop_file: String,
}

/// Fits every structure to the record at `record_path`, writes the loop
/// file of the best to `out`, and the data against the fits to `plot`.
///
/// # Errors
/// A bad record (one line naming the row), no fit, a write failure.
pub fn identify(
    record_path: &Path,
    request: &IdentifyRequest,
    out: &Path,
    plot: Option<&Path>,
) -> Result<IdentifyReport> {
    let raw = read_record(record_path)?;
    let n = raw.t.len();
    let sample_time = raw.sample_time();
    let u_rest = request
        .u_rest
        .unwrap_or(if raw.u[0] == raw.u[1] { raw.u[0] } else { 0.0 });
    let y_rest = raw.y[0];
    let record = Record {
        sample_time,
        u: raw.u.iter().map(|u| u - u_rest).collect(),
        y: raw.y.iter().map(|y| y - y_rest).collect(),
    };
    let fits =
        fit_all(&record).map_err(|e| Error::invalid(format!("{}: {e}", record_path.display())))?;
    let best = &fits[0];
    let text = loop_toml(best, &record, request, sample_time, record_path);
    write_file(out, text.as_bytes())?;
    if let Some(path) = plot {
        draw(path, &raw, &fits, sample_time, y_rest)?;
    }
    Ok(IdentifyReport {
        samples: n,
        sample_time,
        u_rest,
        y_rest,
        fits: fits.iter().map(FitJson::from).collect(),
        loop_file: text,
    })
}

fn loop_toml(
    best: &Fit,
    record: &Record,
    request: &IdentifyRequest,
    dt: f64,
    source: &Path,
) -> String {
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // The output's change at the end of the record (a step test's settled
    // change, a closed-loop episode's setpoint), unless the record ends
    // near rest (a pulse test): then its largest change.
    let end = record.y.last().copied().unwrap_or(0.0).abs();
    let setpoint = request.setpoint.unwrap_or_else(|| {
        let peak = largest(&record.y);
        if end > 0.1 * peak { end } else { peak }
    });
    let u_span = 2.0 * largest(&record.u);
    let [lo, hi] = request.u_limits.unwrap_or([-u_span, u_span]);
    let plant = match best.structure {
        Structure::Fopdt => format!(
            "kind = \"fopdt\"\ngain = {:?}\ntime_constant = {:?}\n",
            best.gain, best.time_constants[0]
        ),
        Structure::Sopdt => format!(
            "kind = \"sopdt\"\ngain = {:?}\ntime_constants = [{:?}, {:?}]\n",
            best.gain, best.time_constants[0], best.time_constants[1]
        ),
        Structure::Integrating => format!(
            "kind = \"integrating\"\ngain = {:?}\nlag = {:?}\n",
            best.gain, best.time_constants[0]
        ),
    };
    let samples = request
        .samples
        .map_or(String::new(), |n| format!("samples = {n}\n"));
    format!(
        "# Identified by `pidtune identify {}`: {} fit, NRMSE {:.4}.\n\
         # Signals are deviations from the rest at the record's first row.\n\
         [plant]\n{plant}dead_time = {:?}\n\n\
         [loop]\nsample_time = {dt:?}\n{samples}setpoint = {setpoint:?}\nu_limits = [{lo:?}, {hi:?}]\n",
        source.display(),
        best.structure.name(),
        best.nrmse,
        best.dead_time,
    )
}

fn draw(path: &Path, raw: &RawRecord, fits: &[Fit], dt: f64, y_rest: f64) -> Result<()> {
    let as_f32 = |v: &[f64], offset: f64| v.iter().map(|x| (x + offset) as f32).collect::<Vec<_>>();
    let (y, u) = (as_f32(&raw.y, 0.0), as_f32(&raw.u, 0.0));
    let responses: Vec<(String, Vec<f32>)> = fits
        .iter()
        .map(|f| {
            (
                format!("{} fit, NRMSE {:.4}", f.structure.name(), f.nrmse),
                as_f32(&f.response, y_rest),
            )
        })
        .collect();
    let colors = [
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
    ];
    let mut traces = vec![Trace {
        label: "record".into(),
        y: &y,
        u: &u,
        color: RGBColor(31, 119, 180),
    }];
    for ((label, response), color) in responses.iter().zip(colors) {
        traces.push(Trace {
            label: label.clone(),
            y: response,
            u: &[],
            color,
        });
    }
    atomically(path, |temporary| {
        Ok(response_figure(
            temporary,
            "The record against each fitted model's response to its input",
            &traces,
            None,
            dt,
            &[],
        )?)
    })
}
