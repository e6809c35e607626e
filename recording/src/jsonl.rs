//! A recording as JSON Lines (docs/recordings.md): one JSON object per line, the
//! events as the file holds them (`manifest`, `update`, `halt`, `end`, later kinds) and
//! one `{"kind":"sample",…}` line per tick with the proto's field names, in file (tick)
//! order. Floats are written in shortest round-trip form, so parsing a line gives the
//! loop's doubles back bit for bit; a non-finite one is the string `"NaN"`, `"inf"` or
//! `"-inf"` (JSON has no such numbers).

use serde::{Serialize, Serializer};

use super::{RecordedEvent, RecordingItem};
use ckcm_control::Vector;
use ckcm_engine::{Sample, SetpointEvent};

/// A double as JSON: a number if finite, else `"NaN"`, `"inf"` or `"-inf"`.
#[derive(Clone, Copy)]
struct Float(f64);

impl Serialize for Float {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0 {
            v if v.is_finite() => s.serialize_f64(v),
            v if v.is_nan() => s.serialize_str("NaN"),
            v if v > 0.0 => s.serialize_str("inf"),
            _ => s.serialize_str("-inf"),
        }
    }
}

fn pair(v: &Vector<2>) -> [Float; 2] {
    [Float(v[0]), Float(v[1])]
}

/// A signal a law may not compute: two values, or an empty list.
fn optional(v: Option<&Vector<2>>) -> Vec<Float> {
    v.map_or_else(Vec::new, |v| pair(v).to_vec())
}

/// One sample line's fields, in the proto's order and with its names.
#[derive(Serialize)]
struct SampleLine {
    kind: &'static str,
    tick: u64,
    t_s: Float,
    q_d_m: [Float; 2],
    q_m: [Float; 2],
    e_m: [Float; 2],
    e_s_m: [Float; 2],
    e_c_m: [Float; 2],
    s: Vec<Float>,
    force_n: [Float; 2],
    h_hat_n: Vec<Float>,
    estimation_error_n: Vec<Float>,
    x_m: [Float; 2],
    x_d_m: [Float; 2],
    /// Remote rig: absent where unknown (no new echo) and on a simulated rig.
    #[serde(skip_serializing_if = "Option::is_none")]
    rtt_s: Option<Float>,
    state_missing: bool,
    /// Remote rig: absent on a simulated rig.
    #[serde(skip_serializing_if = "Option::is_none")]
    rig_time_s: Option<Float>,
    /// Remote rig: two values (`"NaN"` where the rig said nothing); empty on a simulated
    /// rig.
    rig_force_n: Vec<Float>,
    /// Streamed run: the buffer's depth at this tick; absent for a path known ahead.
    #[serde(skip_serializing_if = "Option::is_none")]
    setpoint_depth: Option<u32>,
    /// Streamed run: the newest point's age, s; absent for a path known ahead.
    #[serde(skip_serializing_if = "Option::is_none")]
    setpoint_newest_age_s: Option<Float>,
}

/// One `/setpoints` line: `{"kind":"setpoint","tick":…,"t_s":…,"position_m":[…]}` (with
/// `velocity_m_s`, `acceleration_m_s2` where the point gave them), or
/// `{"kind":"setpoints_closed","tick":…}`.
#[derive(Serialize)]
struct SetpointLine {
    kind: &'static str,
    tick: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    t_s: Option<Float>,
    #[serde(skip_serializing_if = "Option::is_none")]
    position_m: Option<[Float; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    velocity_m_s: Option<[Float; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    acceleration_m_s2: Option<[Float; 2]>,
}

/// Appends one setpoint line (with its `\n`) to `out`.
pub fn push_jsonl_setpoint(out: &mut String, event: &SetpointEvent) {
    let floats = |v: [f64; 2]| v.map(Float);
    let line = match event {
        SetpointEvent::Accepted(a) => SetpointLine {
            kind: "setpoint",
            tick: a.tick,
            t_s: Some(Float(a.point.t_s)),
            position_m: Some(floats(a.point.position_m)),
            velocity_m_s: a.point.velocity_m_s.map(floats),
            acceleration_m_s2: a.point.acceleration_m_s2.map(floats),
        },
        SetpointEvent::Closed { tick } => SetpointLine {
            kind: "setpoints_closed",
            tick: *tick,
            t_s: None,
            position_m: None,
            velocity_m_s: None,
            acceleration_m_s2: None,
        },
    };
    out.push_str(&serde_json::to_string(&line).expect("a setpoint serializes"));
    out.push('\n');
}

/// Appends one sample's line (with its `\n`) to `out`.
pub fn push_jsonl_sample(out: &mut String, s: &Sample<2>) {
    let line = SampleLine {
        kind: "sample",
        tick: s.tick,
        t_s: Float(s.t_s),
        q_d_m: pair(&s.q_d),
        q_m: pair(&s.q),
        e_m: pair(&s.e),
        e_s_m: pair(&s.e_s),
        e_c_m: pair(&s.e_c),
        s: optional(s.s.as_ref()),
        force_n: pair(&s.force),
        h_hat_n: optional(s.h_hat.as_ref()),
        estimation_error_n: optional(s.estimation_error.as_ref()),
        x_m: pair(&s.x),
        x_d_m: pair(&s.x_d),
        rtt_s: s.link.map(|l| l.rtt_s).filter(|r| !r.is_nan()).map(Float),
        state_missing: s.link.is_some_and(|l| l.state_missing),
        rig_time_s: s.link.map(|l| Float(l.rig_time_s)),
        rig_force_n: s
            .link
            .map_or_else(Vec::new, |l| l.rig_force_n.map(Float).to_vec()),
        setpoint_depth: s.setpoints.map(|b| b.depth),
        setpoint_newest_age_s: s.setpoints.map(|b| Float(b.newest_age_s)),
    };
    // Serializing plain numbers, strings and lists cannot fail.
    out.push_str(&serde_json::to_string(&line).expect("a sample serializes"));
    out.push('\n');
}

/// Appends one event's line: the event's JSON as the recording holds it (compact, one
/// line), so kinds this build does not know pass through unchanged.
pub fn push_jsonl_event(out: &mut String, event: &RecordedEvent) {
    out.push_str(event.json.trim_end());
    out.push('\n');
}

/// Appends the line of one item of a recording.
pub fn push_jsonl_item(out: &mut String, item: &RecordingItem) {
    match item {
        RecordingItem::Sample(s) => push_jsonl_sample(out, s),
        RecordingItem::Event(e) => push_jsonl_event(out, e),
        RecordingItem::Setpoint(p) => push_jsonl_setpoint(out, p),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    /// A double read back from a line: a number, or one of the three strings.
    fn float(v: &Value) -> f64 {
        match v {
            Value::String(s) if s == "NaN" => f64::NAN,
            Value::String(s) if s == "inf" => f64::INFINITY,
            Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
            v => v.as_f64().expect("a number"),
        }
    }

    fn floats(v: &Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(float).collect()
    }

    #[test]
    fn sample_lines_give_every_double_back_bit_for_bit() {
        let tricky = [
            0.1,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            123_456.789_012_345_68,
        ];
        for (k, &a) in tricky.iter().enumerate() {
            let b = tricky[(k + 3) % tricky.len()];
            let v = Vector::<2>::new(a, b);
            let sample = Sample {
                tick: k as u64,
                t_s: a,
                q_d: v,
                q: v,
                e: v,
                e_s: v,
                e_c: v,
                s: (k % 2 == 0).then_some(v),
                force: v,
                h_hat: None,
                estimation_error: Some(v),
                x: v,
                x_d: v,
                link: None,
                setpoints: None,
            };
            let mut line = String::new();
            push_jsonl_sample(&mut line, &sample);
            assert!(line.ends_with('\n') && line.matches('\n').count() == 1);
            let json: Value = serde_json::from_str(&line).unwrap();
            assert_eq!(json["kind"], "sample");
            assert_eq!(json["tick"], k as u64);
            let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
            assert!(same(float(&json["t_s"]), a), "{line}");
            for field in [
                "q_d_m",
                "q_m",
                "e_m",
                "e_s_m",
                "e_c_m",
                "force_n",
                "x_m",
                "x_d_m",
                "estimation_error_n",
            ] {
                let got = floats(&json[field]);
                assert!(same(got[0], a) && same(got[1], b), "{field}: {line}");
            }
            assert_eq!(floats(&json["s"]).len(), if k % 2 == 0 { 2 } else { 0 });
            assert!(floats(&json["h_hat_n"]).is_empty());
            // A simulated rig's tick: no link fields but `state_missing: false`.
            assert_eq!(json["state_missing"], false);
            assert!(json.get("rtt_s").is_none() && json.get("rig_time_s").is_none());
            assert!(floats(&json["rig_force_n"]).is_empty());
        }
    }

    #[test]
    fn a_remote_rigs_sample_line_carries_its_link() {
        let v = Vector::<2>::new(0.5, -0.25);
        let mut sample = Sample {
            tick: 7,
            t_s: 0.007,
            q_d: v,
            q: v,
            e: v,
            e_s: v,
            e_c: v,
            s: None,
            force: Vector::<2>::new(20.0, -20.0),
            h_hat: None,
            estimation_error: None,
            x: v,
            x_d: v,
            link: Some(ckcm_plant_interface::LinkTick {
                rtt_s: 1.25e-4,
                state_missing: true,
                rig_time_s: 12.5,
                rig_force_n: [15.0, f64::NAN],
            }),
            setpoints: None,
        };
        let mut line = String::new();
        push_jsonl_sample(&mut line, &sample);
        let json: Value = serde_json::from_str(&line).unwrap();
        assert_eq!(float(&json["rtt_s"]), 1.25e-4);
        assert_eq!(json["state_missing"], true);
        assert_eq!(float(&json["rig_time_s"]), 12.5);
        let rig = floats(&json["rig_force_n"]);
        assert!(rig[0] == 15.0 && rig[1].is_nan(), "{line}");
        // No new echo: the round trip is left out, as the proto leaves it unset.
        sample.link.as_mut().unwrap().rtt_s = f64::NAN;
        let mut line = String::new();
        push_jsonl_sample(&mut line, &sample);
        let json: Value = serde_json::from_str(&line).unwrap();
        assert!(json.get("rtt_s").is_none(), "{line}");
    }
}
