//! The base board's commands and replies, as text lines.
//!
//! Commands are one letter, then arguments separated by spaces, ended by CR (`\r`);
//! replies are Arduino `Serial.println` lines, ended by CR LF (`\r\n`). From
//! `ROSArduinoBridge.ino` (hbrobotics/ros_arduino_bridge) and the `o` command of later
//! forks:
//!
//! | command | meaning | reply |
//! | --- | --- | --- |
//! | `e` | read encoders | `<left> <right>` (counts) |
//! | `r` | reset encoders (and the PID) | `OK` |
//! | `m <l> <r>` | target speeds, counts per PID interval | `OK` |
//! | `o <l> <r>` | raw PWM, −255…255 | `OK` |
//! | `u <Kp>:<Kd>:<Ki>:<Ko>` | PID gains (integers) | `OK` |
//! | `b` | baud rate | `<baud>` |
//! | anything else | | `Invalid Command` |

use super::Error;

/// A command from the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// `e`: read the encoder counts.
    ReadEncoders,
    /// `r`: reset the encoder counts (and the PID state).
    ResetEncoders,
    /// `m <l> <r>`: target speeds, encoder counts per PID interval (`PID_RATE` 30 Hz).
    /// `m 0 0` stops the motors.
    MotorSpeeds {
        /// Left wheel.
        left: i32,
        /// Right wheel.
        right: i32,
    },
    /// `o <l> <r>`: raw PWM, bypassing the PID.
    RawPwm {
        /// Left wheel.
        left: i32,
        /// Right wheel.
        right: i32,
    },
    /// `u <Kp>:<Kd>:<Ki>:<Ko>`: PID gains.
    UpdatePid {
        /// Proportional gain.
        kp: i32,
        /// Derivative gain.
        kd: i32,
        /// Integral gain.
        ki: i32,
        /// Output scale divisor.
        ko: i32,
    },
    /// `b`: the baud rate.
    GetBaud,
}

impl Command {
    /// Appends the command line, CR included.
    ///
    /// ```
    /// use scantwin_hw::base::Command;
    /// let mut v = Vec::new();
    /// Command::MotorSpeeds { left: 12, right: -3 }.encode(&mut v);
    /// assert_eq!(v, b"m 12 -3\r");
    /// ```
    pub fn encode(&self, out: &mut Vec<u8>) {
        let line = match self {
            Command::ReadEncoders => "e".to_string(),
            Command::ResetEncoders => "r".to_string(),
            Command::MotorSpeeds { left, right } => format!("m {left} {right}"),
            Command::RawPwm { left, right } => format!("o {left} {right}"),
            Command::UpdatePid { kp, kd, ki, ko } => format!("u {kp}:{kd}:{ki}:{ko}"),
            Command::GetBaud => "b".to_string(),
        };
        out.extend_from_slice(line.as_bytes());
        out.push(super::COMMAND_END);
    }

    /// Parses a command line (terminator removed).
    pub fn parse_line(line: &[u8]) -> Result<Self, Error> {
        let text = String::from_utf8_lossy(line);
        let mut words = text.split_ascii_whitespace();
        let letter = words.next().unwrap_or("");
        let args: Vec<&str> = words.collect();
        let bad = |expected| Error::BadArguments {
            line: text.to_string(),
            expected,
        };
        let ints = |args: &[&str], n: usize, expected| -> Result<Vec<i32>, Error> {
            if args.len() != n {
                return Err(bad(expected));
            }
            args.iter()
                .map(|a| a.parse::<i32>().map_err(|_| bad(expected)))
                .collect()
        };
        match letter {
            "e" | "r" | "b" if !args.is_empty() => Err(bad("no arguments")),
            "e" => Ok(Command::ReadEncoders),
            "r" => Ok(Command::ResetEncoders),
            "b" => Ok(Command::GetBaud),
            "m" | "o" => {
                let v = ints(&args, 2, "two integers")?;
                Ok(if letter == "m" {
                    Command::MotorSpeeds {
                        left: v[0],
                        right: v[1],
                    }
                } else {
                    Command::RawPwm {
                        left: v[0],
                        right: v[1],
                    }
                })
            }
            "u" => {
                const FOUR: &str = "four integers Kp:Kd:Ki:Ko";
                if args.len() != 1 {
                    return Err(bad(FOUR));
                }
                let parts: Vec<&str> = args[0].split(':').collect();
                let v = ints(&parts, 4, FOUR)?;
                Ok(Command::UpdatePid {
                    kp: v[0],
                    kd: v[1],
                    ki: v[2],
                    ko: v[3],
                })
            }
            _ => Err(Error::UnknownCommand {
                line: text.to_string(),
            }),
        }
    }
}

/// A reply from the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reply {
    /// `OK`.
    Ok,
    /// `<left> <right>`: encoder counts (the reply to `e`).
    Encoders {
        /// Left count.
        left: i64,
        /// Right count.
        right: i64,
    },
    /// One integer (the reply to `b`, the baud rate).
    Number(i64),
    /// `Invalid Command`.
    InvalidCommand,
}

impl Reply {
    /// Appends the reply line, CR LF included.
    ///
    /// ```
    /// use scantwin_hw::base::Reply;
    /// let mut v = Vec::new();
    /// Reply::Encoders { left: -5, right: 1200 }.encode(&mut v);
    /// assert_eq!(v, b"-5 1200\r\n");
    /// ```
    pub fn encode(&self, out: &mut Vec<u8>) {
        let line = match self {
            Reply::Ok => "OK".to_string(),
            Reply::Encoders { left, right } => format!("{left} {right}"),
            Reply::Number(n) => n.to_string(),
            Reply::InvalidCommand => "Invalid Command".to_string(),
        };
        out.extend_from_slice(line.as_bytes());
        out.extend_from_slice(b"\r\n");
    }

    /// Parses a reply line (terminator removed).
    pub fn parse_line(line: &[u8]) -> Result<Self, Error> {
        let text = String::from_utf8_lossy(line);
        let t = text.trim_matches(|c: char| c.is_ascii_whitespace());
        let bad = || Error::BadReply {
            line: text.to_string(),
        };
        match t {
            "OK" => return Ok(Reply::Ok),
            "Invalid Command" => return Ok(Reply::InvalidCommand),
            _ => {}
        }
        let nums: Vec<&str> = t.split_ascii_whitespace().collect();
        let int = |s: &str| s.parse::<i64>().map_err(|_| bad());
        match nums.as_slice() {
            [n] => Ok(Reply::Number(int(n)?)),
            [l, r] => Ok(Reply::Encoders {
                left: int(l)?,
                right: int(r)?,
            }),
            _ => Err(bad()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_parse_as_the_firmware_reads_them() {
        assert_eq!(
            Command::parse_line(b"u 20:12:0:50"),
            Ok(Command::UpdatePid {
                kp: 20,
                kd: 12,
                ki: 0,
                ko: 50
            })
        );
        assert_eq!(
            Command::parse_line(b"o -255 255"),
            Ok(Command::RawPwm {
                left: -255,
                right: 255
            })
        );
        assert!(matches!(
            Command::parse_line(b"m 1"),
            Err(Error::BadArguments { .. })
        ));
        assert!(matches!(
            Command::parse_line(b"z"),
            Err(Error::UnknownCommand { .. })
        ));
    }

    #[test]
    fn replies_parse() {
        assert_eq!(Reply::parse_line(b"57600"), Ok(Reply::Number(57600)));
        assert_eq!(Reply::parse_line(b"OK"), Ok(Reply::Ok));
        assert_eq!(
            Reply::parse_line(b"Invalid Command"),
            Ok(Reply::InvalidCommand)
        );
        assert!(Reply::parse_line(b"1 2 3").is_err());
        assert!(Reply::parse_line(b"O K").is_err());
    }
}
