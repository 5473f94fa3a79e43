//! The calibration's input: one tuple per interval, and the reader of the tuple format
//! (a whitespace-separated stream of JSON objects `{"T", "phi_l", "phi_r", "sm"}`).

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use thiserror::Error;

/// One interval of the drive: how long it lasted, how fast each wheel turned on
/// average, and how the sensor moved over it, in its own frame at the interval's start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OdometryTuple {
    /// The interval T, s.
    #[serde(rename = "T")]
    pub interval_s: f64,
    /// The left wheel's mean angular velocity φ_L over the interval, rad/s (the wheel
    /// turned `φ_L · T`).
    #[serde(rename = "phi_l")]
    pub left_rate_rps: f64,
    /// The right wheel's mean angular velocity φ_R, rad/s.
    #[serde(rename = "phi_r")]
    pub right_rate_rps: f64,
    /// The sensor's motion over the interval `(x m, y m, θ rad)`, in the sensor's frame
    /// at the start of the interval.
    #[serde(rename = "sm")]
    pub sensor_motion: [f64; 3],
}

impl OdometryTuple {
    /// The left and right wheels' rotations over the interval, rad.
    pub fn wheel_angles_rad(&self) -> (f64, f64) {
        (
            self.left_rate_rps * self.interval_s,
            self.right_rate_rps * self.interval_s,
        )
    }

    /// Whether every field is finite and the interval positive.
    pub fn is_valid(&self) -> bool {
        self.interval_s.is_finite()
            && self.interval_s > 0.0
            && self.left_rate_rps.is_finite()
            && self.right_rate_rps.is_finite()
            && self.sensor_motion.iter().all(|v| v.is_finite())
    }
}

/// Why a tuple stream could not be read: the line (1-based) and what is wrong there.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("line {line}: {message}")]
pub struct TupleReadError {
    /// The line of the offending object or character, from 1.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// A tuple read from a stream, with the line its object starts on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinedTuple {
    /// The line the tuple's object starts on, from 1.
    pub line: usize,
    /// The tuple.
    pub tuple: OdometryTuple,
}

/// Reads a tuple stream: JSON objects with the numbers `T` (> 0, s), `phi_l` and
/// `phi_r` (rad/s) and the array `sm` of three numbers (m, m, rad), separated by
/// whitespace (one a line as a rule; two may share a line). Other keys are ignored.
/// The first bad object or character is an error naming its line.
pub fn read_tuples(text: &str) -> Result<Vec<LinedTuple>, TupleReadError> {
    let line_at = |offset: usize| {
        1 + text.as_bytes()[..offset.min(text.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    };
    let mut stream = serde_json::Deserializer::from_str(text).into_iter::<Value>();
    let mut tuples = Vec::new();
    loop {
        // The object starts at the first non-whitespace byte after the previous one.
        let end_of_previous = stream.byte_offset();
        let start = text[end_of_previous..]
            .find(|c: char| !c.is_whitespace())
            .map_or(text.len(), |skip| end_of_previous + skip);
        let Some(item) = stream.next() else { break };
        let line = line_at(start);
        // serde_json's message ends with its own "at line L column C".
        let value = item.map_err(|e| TupleReadError {
            line,
            message: format!("not a JSON object: {e}"),
        })?;
        let object = value.as_object().ok_or_else(|| TupleReadError {
            line,
            message: "expected a JSON object {\"T\", \"phi_l\", \"phi_r\", \"sm\"}".into(),
        })?;
        let tuple = tuple_from(object).map_err(|message| TupleReadError { line, message })?;
        tuples.push(LinedTuple { line, tuple });
    }
    Ok(tuples)
}

fn tuple_from(object: &Map<String, Value>) -> Result<OdometryTuple, String> {
    let number = |key: &str| -> Result<f64, String> {
        let value = object
            .get(key)
            .ok_or_else(|| format!("key `{key}`: missing"))?;
        value
            .as_f64()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("key `{key}`: expected a finite number, found {value}"))
    };
    let interval_s = number("T")?;
    if interval_s <= 0.0 {
        return Err(format!(
            "key `T`: the interval must be positive, found {interval_s}"
        ));
    }
    let left_rate_rps = number("phi_l")?;
    let right_rate_rps = number("phi_r")?;
    let sm = object.get("sm").ok_or("key `sm`: missing")?;
    let items = sm
        .as_array()
        .filter(|items| items.len() == 3)
        .ok_or_else(|| format!("key `sm`: expected an array [x, y, theta], found {sm}"))?;
    let mut sensor_motion = [0.0; 3];
    for (i, (slot, item)) in sensor_motion.iter_mut().zip(items).enumerate() {
        *slot = item
            .as_f64()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("key `sm[{i}]`: expected a finite number, found {item}"))?;
    }
    Ok(OdometryTuple {
        interval_s,
        left_rate_rps,
        right_rate_rps,
        sensor_motion,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_one_a_line_and_two_on_a_line() {
        let text = concat!(
            "{ \"T\": 0.5, \"phi_l\": 1.0, \"phi_r\": -1.0, \"sm\": [0.001, -0.002, 0.3] }\n",
            "\n",
            "{\"T\": 1, \"phi_l\": 2, \"phi_r\": 2, \"sm\": [0.07, 0, 0]}",
            "{\"T\": 2, \"phi_l\": 0, \"phi_r\": 3, \"sm\": [0.1, 0.05, 0.5], \"extra\": 1}\n",
        );
        let tuples = read_tuples(text).unwrap();
        let lines: Vec<usize> = tuples.iter().map(|t| t.line).collect();
        assert_eq!(lines, [1, 3, 3]);
        assert_eq!(
            tuples[0].tuple,
            OdometryTuple {
                interval_s: 0.5,
                left_rate_rps: 1.0,
                right_rate_rps: -1.0,
                sensor_motion: [0.001, -0.002, 0.3],
            }
        );
        assert_eq!(tuples[2].tuple.wheel_angles_rad(), (0.0, 6.0));
        assert!(read_tuples("  \n\n").unwrap().is_empty());
    }

    fn error_of(text: &str) -> TupleReadError {
        match read_tuples(text) {
            Ok(tuples) => panic!("read {} tuples from a bad stream", tuples.len()),
            Err(e) => e,
        }
    }

    #[test]
    fn bad_objects_name_their_line_and_key() {
        let good = "{\"T\": 1, \"phi_l\": 2, \"phi_r\": 2, \"sm\": [0.07, 0, 0]}\n";
        let cases = [
            (
                "{\"T\": 1, \"phi_r\": 2, \"sm\": [0, 0, 0]}",
                "`phi_l`: missing",
            ),
            (
                "{\"T\": 0, \"phi_l\": 2, \"phi_r\": 2, \"sm\": [0, 0, 0]}",
                "`T`",
            ),
            (
                "{\"T\": 1, \"phi_l\": \"2\", \"phi_r\": 2, \"sm\": [0, 0, 0]}",
                "`phi_l`",
            ),
            (
                "{\"T\": 1, \"phi_l\": 2, \"phi_r\": 2, \"sm\": [0, 0]}",
                "`sm`",
            ),
            (
                "{\"T\": 1, \"phi_l\": 2, \"phi_r\": 2, \"sm\": [0, null, 0]}",
                "`sm[1]`",
            ),
            ("[1, 2, 3]", "expected a JSON object"),
            ("{\"T\": 1, \"phi_l\": 2,", "not a JSON object"),
            ("T=1 phi_l=2", "not a JSON object"),
        ];
        for (bad, what) in cases {
            let text = format!("{good}{good}\n{bad}\n{good}");
            let e = error_of(&text);
            assert_eq!(e.line, 4, "{bad}: {e}");
            assert!(e.to_string().contains(what), "{bad}: {e}");
            assert!(e.to_string().starts_with("line 4: "), "{e}");
        }
    }
}
