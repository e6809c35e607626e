//! Run recordings: one self-describing JSON Lines file per run — a manifest line, one
//! line per tick, and an end line — plus reading them back and CSV export.
//!
//! Floats are written in shortest round-trip form, so a sample read back equals the
//! sample the loop produced, bit for bit. The one exception: JSON has no NaN or infinity,
//! so a non-finite value (a faulted run's last samples, x where q has no forward
//! kinematics) is written as `null` and read back as NaN.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use ckcm_control::Vector;
use serde::{Deserialize, Serialize};

use crate::outcome::EndRecord;
use ckcm_engine::Sample;

/// The first line of a recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Software that wrote it.
    pub software: String,
    /// Run id.
    pub run_id: String,
    /// Rig id.
    pub rig_id: String,
    /// Controller id.
    pub controller_id: String,
    /// Law, gains and options.
    pub controller: ckcm_control::ControllerConfig,
    /// Plant model and simulation options.
    pub plant: ckcm_plant_sim::SimConfig,
    /// Desired path.
    pub trajectory: ckcm_plant_sim::TrajectorySpec,
    /// `realtime` or `accelerated`.
    pub clock: String,
    /// Requested run length, s.
    pub duration_s: f64,
    /// Control period, s.
    pub period_s: f64,
    /// Ticks planned.
    pub total_ticks: u64,
    /// Force limit per joint, N (null: none).
    pub force_limit_n: Option<[f64; 2]>,
    /// Wall-clock start, seconds since the Unix epoch.
    pub started_unix_s: f64,
}

/// The format name every manifest carries.
pub const FORMAT: &str = "ckcm-recording";
/// The format version this build writes.
pub const FORMAT_VERSION: u32 = 1;

impl Manifest {
    /// The manifest of one run in this build's format and version, naming this build as
    /// the software that wrote it.
    // One argument per field of the file's first line: a parameter struct would be a
    // second copy of `Manifest`, and the format fields are what this constructor owns.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        run_id: &str,
        rig_id: &str,
        controller_id: &str,
        controller: ckcm_control::ControllerConfig,
        plant: ckcm_plant_sim::SimConfig,
        trajectory: ckcm_plant_sim::TrajectorySpec,
        clock: &str,
        duration_s: f64,
        period_s: f64,
        total_ticks: u64,
        force_limit_n: Option<[f64; 2]>,
        started_unix_s: f64,
    ) -> Self {
        Manifest {
            format: FORMAT.into(),
            version: FORMAT_VERSION,
            software: format!("ckcmd {}", env!("CARGO_PKG_VERSION")),
            run_id: run_id.to_owned(),
            rig_id: rig_id.to_owned(),
            controller_id: controller_id.to_owned(),
            controller,
            plant,
            trajectory,
            clock: clock.to_owned(),
            duration_s,
            period_s,
            total_ticks,
            force_limit_n,
            started_unix_s,
        }
    }
}

/// One tick as stored.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedSample {
    /// Tick index.
    pub tick: u64,
    /// Run time, s.
    #[serde(deserialize_with = "ckcm_engine::json_float::f64_or_nan")]
    pub t_s: f64,
    /// q_d, m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub q_d: [f64; 2],
    /// q, m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub q: [f64; 2],
    /// e, m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub e: [f64; 2],
    /// e_s, m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub e_s: [f64; 2],
    /// e_c, m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub e_c: [f64; 2],
    /// s.
    #[serde(default, deserialize_with = "ckcm_engine::json_float::opt_pair_or_nan")]
    pub s: Option<[f64; 2]>,
    /// Applied force, N.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub force: [f64; 2],
    /// Ĥ, N.
    #[serde(default, deserialize_with = "ckcm_engine::json_float::opt_pair_or_nan")]
    pub h_hat: Option<[f64; 2]>,
    /// H − Ĥ, N.
    #[serde(default, deserialize_with = "ckcm_engine::json_float::opt_pair_or_nan")]
    pub estimation_error: Option<[f64; 2]>,
    /// (x, y), m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub x: [f64; 2],
    /// (x_d, y_d), m.
    #[serde(deserialize_with = "ckcm_engine::json_float::pair_or_nan")]
    pub x_d: [f64; 2],
}

fn arr(v: &Vector<2>) -> [f64; 2] {
    [v[0], v[1]]
}

impl From<&Sample<2>> for RecordedSample {
    fn from(s: &Sample<2>) -> Self {
        RecordedSample {
            tick: s.tick,
            t_s: s.t_s,
            q_d: arr(&s.q_d),
            q: arr(&s.q),
            e: arr(&s.e),
            e_s: arr(&s.e_s),
            e_c: arr(&s.e_c),
            s: s.s.as_ref().map(arr),
            force: arr(&s.force),
            h_hat: s.h_hat.as_ref().map(arr),
            estimation_error: s.estimation_error.as_ref().map(arr),
            x: arr(&s.x),
            x_d: arr(&s.x_d),
        }
    }
}

impl From<&RecordedSample> for Sample<2> {
    fn from(r: &RecordedSample) -> Self {
        let v = |a: [f64; 2]| Vector::<2>::from(a);
        Sample {
            tick: r.tick,
            t_s: r.t_s,
            q_d: v(r.q_d),
            q: v(r.q),
            e: v(r.e),
            e_s: v(r.e_s),
            e_c: v(r.e_c),
            s: r.s.map(v),
            force: v(r.force),
            h_hat: r.h_hat.map(v),
            estimation_error: r.estimation_error.map(v),
            x: v(r.x),
            x_d: v(r.x_d),
        }
    }
}

/// One line of the file. Built and dropped one at a time, so variant sizes don't matter.
#[allow(clippy::large_enum_variant)]
#[derive(Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Line {
    Manifest(Box<Manifest>),
    Sample(RecordedSample),
    End(Box<EndRecord>),
}

/// Recording I/O failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be written or read.
    #[error("recording {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A line is not a recording line.
    #[error("recording {path}, line {line}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Writes one run's recording.
pub struct RecordingWriter {
    path: PathBuf,
    out: BufWriter<File>,
    written: u64,
}

impl RecordingWriter {
    /// Creates `path` and writes the manifest line.
    pub fn create(path: &Path, manifest: &Manifest) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        let mut writer = RecordingWriter {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            written: 0,
        };
        writer.line(&Line::Manifest(Box::new(manifest.clone())))?;
        writer.out.flush().map_err(io)?;
        Ok(writer)
    }

    fn line(&mut self, line: &Line) -> Result<(), RecordingError> {
        let io = |source| RecordingError::Io {
            path: self.path.clone(),
            source,
        };
        serde_json::to_writer(&mut self.out, line).map_err(|e| io(e.into()))?;
        self.out.write_all(b"\n").map_err(io)
    }

    /// Appends one sample.
    pub fn sample(&mut self, sample: &Sample<2>) -> Result<(), RecordingError> {
        self.line(&Line::Sample(RecordedSample::from(sample)))?;
        self.written += 1;
        Ok(())
    }

    /// Samples written so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Writes the end line, flushes and syncs the file to disk.
    pub fn finish(mut self, end: &EndRecord) -> Result<PathBuf, RecordingError> {
        self.line(&Line::End(Box::new(end.clone())))?;
        let io = |source| RecordingError::Io {
            path: self.path.clone(),
            source,
        };
        self.out.flush().map_err(io)?;
        self.out.get_ref().sync_all().map_err(io)?;
        Ok(self.path)
    }
}

/// A recording read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The manifest.
    pub manifest: Manifest,
    /// Every sample, in tick order.
    pub samples: Vec<Sample<2>>,
    /// The end line; `None` if the writer never finished (the daemon was killed).
    pub end: Option<EndRecord>,
}

/// Reads a whole recording.
pub fn read(path: &Path) -> Result<Recording, RecordingError> {
    let file = File::open(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut manifest = None;
    let mut samples = Vec::new();
    let mut end = None;
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let format = |message: String| RecordingError::Format {
            path: path.to_path_buf(),
            line: i + 1,
            message,
        };
        match serde_json::from_str::<Line>(&line).map_err(|e| format(e.to_string()))? {
            Line::Manifest(m) if i == 0 => manifest = Some(*m),
            Line::Manifest(_) => return Err(format("a second manifest".into())),
            Line::Sample(s) => samples.push(Sample::from(&s)),
            Line::End(e) => end = Some(*e),
        }
    }
    let manifest = manifest.ok_or_else(|| RecordingError::Format {
        path: path.to_path_buf(),
        line: 1,
        message: "no manifest line".into(),
    })?;
    Ok(Recording {
        manifest,
        samples,
        end,
    })
}

/// The CSV header of [`csv_line`].
pub const CSV_HEADER: &str = "tick,t_s,q_d1_m,q_d2_m,q1_m,q2_m,e1_m,e2_m,e_s1_m,e_s2_m,e_c1_m,e_c2_m,s1,s2,force1_n,force2_n,h_hat1_n,h_hat2_n,estimation_error1_n,estimation_error2_n,x_m,y_m,x_d_m,y_d_m\n";

/// One CSV line (empty cells where a law has no s, Ĥ or estimation error).
pub fn csv_line(s: &Sample<2>) -> String {
    use std::fmt::Write as _;
    fn pair(out: &mut String, v: Option<&Vector<2>>) {
        match v {
            Some(v) => {
                let _ = write!(out, ",{},{}", v[0], v[1]);
            }
            None => out.push_str(",,"),
        }
    }
    let mut out = String::with_capacity(320);
    let _ = write!(out, "{},{}", s.tick, s.t_s);
    for v in [&s.q_d, &s.q, &s.e, &s.e_s, &s.e_c] {
        pair(&mut out, Some(v));
    }
    pair(&mut out, s.s.as_ref());
    pair(&mut out, Some(&s.force));
    pair(&mut out, s.h_hat.as_ref());
    pair(&mut out, s.estimation_error.as_ref());
    pair(&mut out, Some(&s.x));
    pair(&mut out, Some(&s.x_d));
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::{EndReason, TimingStats};
    use ckcm_control::LawKind;

    use ckcm_engine::SimulatedEngine;
    use ckcm_engine::reproduction::{PaperOptions, paper_controller, paper_engine};

    /// A paper engine of `kind` for `duration_s`, its manifest (an accelerated run on a
    /// default plant), and a recording path in a scratch folder named after `test`.
    fn paper_run(
        kind: LawKind,
        duration_s: f64,
        test: &str,
    ) -> (SimulatedEngine, Manifest, PathBuf) {
        let options = PaperOptions {
            duration_s,
            ..PaperOptions::default()
        };
        let engine = paper_engine(kind, &options).unwrap();
        let manifest = Manifest::new(
            "r1",
            "sim0",
            "c1",
            paper_controller(kind, &options),
            ckcm_plant_sim::SimConfig::default(),
            ckcm_plant_sim::TrajectorySpec::Paper,
            "accelerated",
            duration_s,
            options.period_s,
            engine.total_ticks(),
            None,
            0.0,
        );
        let dir = std::env::temp_dir().join(format!("ckcm-recorder-{test}-{}", std::process::id()));
        (engine, manifest, dir.join("run.jsonl"))
    }

    #[test]
    fn a_recording_reads_back_bit_for_bit_with_its_manifest_and_end() {
        let (mut engine, manifest, path) = paper_run(LawKind::SynTdeNftsmc, 0.05, "test");
        let mut writer = RecordingWriter::create(&path, &manifest).unwrap();
        let mut samples = Vec::new();
        engine.run_to_end(|s| {
            writer.sample(s).unwrap();
            samples.push(*s);
        });
        assert_eq!(writer.written(), samples.len() as u64);
        let end = EndRecord {
            reason: EndReason::Completed,
            fault: None,
            ticks: samples.len() as u64,
            metrics: engine.metrics().summary(),
            timing: TimingStats::default(),
            halt: None,
            saturated_ticks: [0, 0],
        };
        writer.finish(&end).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back.manifest, manifest);
        assert_eq!(back.samples, samples, "bit-for-bit");
        assert_eq!(back.end, Some(end));
        let csv = csv_line(&samples[3]);
        assert_eq!(csv.matches(',').count(), CSV_HEADER.matches(',').count());
        assert!(csv.starts_with("3,"));
        std::fs::remove_dir_all(path.parent().unwrap()).ok();
    }

    #[test]
    fn non_finite_values_are_read_back_as_nan() {
        // A faulted run's last samples, and x where q has no forward kinematics, are not
        // finite; such a recording could not be read at all (ReadRecording, ExportCsv
        // and Subscribe from_start answered INTERNAL).
        let (mut engine, manifest, path) = paper_run(LawKind::SynTdeSmc, 0.01, "nan");
        let mut writer = RecordingWriter::create(&path, &manifest).unwrap();
        let mut sample = engine.step().unwrap();
        sample.x = Vector::<2>::new(f64::NAN, f64::INFINITY);
        sample.force[1] = f64::NEG_INFINITY;
        sample.s = Some(Vector::<2>::new(1.0, f64::NAN));
        writer.sample(&sample).unwrap();
        let mut metrics = engine.metrics().summary();
        metrics.aate_mm[0] = f64::INFINITY;
        metrics.max_abs_force_n = f64::NAN;
        writer
            .finish(&EndRecord {
                reason: EndReason::Fault,
                fault: Some("diverged".into()),
                ticks: 1,
                metrics,
                timing: TimingStats::default(),
                halt: None,
                saturated_ticks: [0, 0],
            })
            .unwrap();
        let back = read(&path).unwrap();
        let s = &back.samples[0];
        assert!(s.x[0].is_nan() && s.x[1].is_nan() && s.force[1].is_nan());
        assert_eq!(s.force[0], sample.force[0]);
        assert_eq!(s.s.unwrap()[0], 1.0);
        assert!(s.s.unwrap()[1].is_nan());
        assert_eq!(s.h_hat, sample.h_hat);
        let end = back.end.unwrap();
        assert!(end.metrics.aate_mm[0].is_nan() && end.metrics.max_abs_force_n.is_nan());
        assert_eq!(
            end.metrics.aate_mm[1],
            engine.metrics().summary().aate_mm[1]
        );
        std::fs::remove_dir_all(path.parent().unwrap()).ok();
    }

    #[test]
    fn csv_leaves_cells_empty_for_missing_signals() {
        let mut engine = paper_engine(
            LawKind::Linear,
            &PaperOptions {
                duration_s: 0.01,
                ..PaperOptions::default()
            },
        )
        .unwrap();
        let line = csv_line(&engine.step().unwrap());
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        assert_eq!(cells.len(), 24);
        // s, Ĥ and H − Ĥ are empty for LINEAR; the force is not.
        assert_eq!(&cells[12..14], ["", ""]);
        assert!(!cells[14].is_empty());
        assert_eq!(&cells[16..20], ["", "", "", ""]);
    }
}
