//! The parameters a sweep varies, their values (`--param NAME=V1,V2,…`, and for the
//! integer ones ranges `A..B`) and the grid of runs: the cartesian product of every
//! parameter's values and the seeds.

use std::fmt;

use crate::pipeline::RunSettings;

/// A parameter of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// The generated room `generated:N` of every run (an integer): instead of the
    /// sweep's `--scene`.
    Room,
    /// Seed of every random draw (an integer).
    Seed,
    /// Injected mount yaw α, rad.
    Alpha,
    /// Injected mount pitch β, rad.
    Beta,
    /// Injected mount roll γ, rad.
    Gamma,
    /// Wheel slip fraction, [0, 1).
    Slip,
    /// Factor on the lidar's range σ, ≥ 0.
    LidarNoise,
    /// Factor on the IMU's errors, ≥ 0.
    ImuNoise,
}

impl Param {
    /// Every parameter, in the order of the CSV's columns.
    pub const ALL: [Param; 8] = [
        Param::Room,
        Param::Seed,
        Param::Alpha,
        Param::Beta,
        Param::Gamma,
        Param::Slip,
        Param::LidarNoise,
        Param::ImuNoise,
    ];

    /// Its name on the command line and in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            Param::Room => "room",
            Param::Seed => "seed",
            Param::Alpha => "alpha",
            Param::Beta => "beta",
            Param::Gamma => "gamma",
            Param::Slip => "slip",
            Param::LidarNoise => "lidar_noise",
            Param::ImuNoise => "imu_noise",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether its values are whole numbers (seeds), which may be given as ranges.
    fn is_integer(self) -> bool {
        matches!(self, Param::Room | Param::Seed)
    }

    /// Parses one item of a value list: a value, or for an integer parameter a range
    /// `A..B` (B excluded, as Rust writes it), checking the range.
    fn parse_values(self, text: &str) -> Result<Vec<f64>, String> {
        let Some((from, to)) = text.split_once("..") else {
            return self.parse_value(text).map(|v| vec![v]);
        };
        if !self.is_integer() {
            return Err(format!(
                "{}: `{text}`: ranges A..B are for the integer parameters (room, seed)",
                self.name()
            ));
        }
        let (from, to) = (self.parse_value(from.trim())?, self.parse_value(to.trim())?);
        if to <= from {
            return Err(format!(
                "{}: `{text}` is empty (A..B runs from A to B − 1)",
                self.name()
            ));
        }
        if to - from > MAX_RANGE as f64 {
            return Err(format!(
                "{}: `{text}`: at most {MAX_RANGE} values in a range",
                self.name()
            ));
        }
        Ok((from as u64..to as u64).map(|v| v as f64).collect())
    }

    /// Parses one value, checking its range.
    fn parse_value(self, text: &str) -> Result<f64, String> {
        let bad = |expected: &str| format!("{}: `{text}` is not {expected}", self.name());
        if self.is_integer() {
            let what = if self == Param::Room {
                "a room's seed (an integer ≥ 0)"
            } else {
                "a seed (an integer ≥ 0)"
            };
            let seed: u64 = text.parse().map_err(|_| bad(what))?;
            // Seeds are carried as f64 in the grid: keep them exact.
            if seed > (1 << 53) {
                return Err(bad("a seed ≤ 2^53"));
            }
            return Ok(seed as f64);
        }
        let value: f64 = text.parse().map_err(|_| bad("a number"))?;
        if !value.is_finite() {
            return Err(bad("a finite number"));
        }
        match self {
            Param::Alpha | Param::Beta | Param::Gamma if value.abs() > 0.5 => {
                Err(bad("an angle within ±0.5 rad"))
            }
            Param::Slip if !(0.0..1.0).contains(&value) => Err(bad("a fraction in [0, 1)")),
            Param::LidarNoise | Param::ImuNoise if value < 0.0 => Err(bad("a factor ≥ 0")),
            _ => Ok(value),
        }
    }

    /// Its value in `settings`; `None` for `room` when the runs drive the sweep's scene.
    pub fn value(self, settings: &RunSettings) -> Option<f64> {
        Some(match self {
            Param::Room => return settings.room.map(|room| room as f64),
            Param::Seed => settings.seed as f64,
            Param::Alpha => settings.mount_error.alpha_rad,
            Param::Beta => settings.mount_error.beta_rad,
            Param::Gamma => settings.mount_error.gamma_rad,
            Param::Slip => settings.slip_fraction,
            Param::LidarNoise => settings.lidar_noise_scale,
            Param::ImuNoise => settings.imu_noise_scale,
        })
    }

    /// Its value in `settings` as the CSV's cell: [`Param::format`], empty without one.
    pub fn cell(self, settings: &RunSettings) -> String {
        self.value(settings)
            .map_or_else(String::new, |v| self.format(v))
    }

    fn set(self, settings: &mut RunSettings, value: f64) {
        match self {
            Param::Room => settings.room = Some(value as u64),
            Param::Seed => settings.seed = value as u64,
            Param::Alpha => settings.mount_error.alpha_rad = value,
            Param::Beta => settings.mount_error.beta_rad = value,
            Param::Gamma => settings.mount_error.gamma_rad = value,
            Param::Slip => settings.slip_fraction = value,
            Param::LidarNoise => settings.lidar_noise_scale = value,
            Param::ImuNoise => settings.imu_noise_scale = value,
        }
    }

    /// `room` and `seed` as integers, the others as Rust prints an `f64` (shortest exact
    /// form).
    pub fn format(self, value: f64) -> String {
        if self.is_integer() {
            format!("{}", value as u64)
        } else {
            format!("{value}")
        }
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The most values one range `A..B` may give.
const MAX_RANGE: u64 = 100_000;

/// One `--param NAME=V1,V2,…`.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter.
    pub param: Param,
    /// Its values, in the order given.
    pub values: Vec<f64>,
}

/// The clap value parser of `--param`: the error names the parameter or the value.
pub fn parse_axis(text: &str) -> Result<Axis, String> {
    let known = || {
        Param::ALL
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let Some((name, values)) = text.split_once('=') else {
        return Err(format!(
            "`{text}`: expected NAME=V1,V2,… (or NAME=A..B for room and seed) with NAME one of {}",
            known()
        ));
    };
    let name = name.trim();
    let param = Param::from_name(name)
        .ok_or_else(|| format!("unknown parameter `{name}` (known: {})", known()))?;
    let mut parsed = Vec::new();
    for item in values.split(',') {
        parsed.extend(param.parse_values(item.trim())?);
    }
    Ok(Axis {
        param,
        values: parsed,
    })
}

/// One run of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    /// Its place in the grid (the CSV's `run`), from 0.
    pub index: usize,
    /// Its settings.
    pub settings: RunSettings,
}

/// The grid: every combination of the axes' values (the first axis varies slowest),
/// each for every seed (fastest). Seeds are `0..seeds` unless an axis gives `seed`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The swept parameters, in the order given (the seed last when not given).
    pub axes: Vec<Axis>,
    /// The runs.
    pub points: Vec<GridPoint>,
}

impl Grid {
    /// Builds the grid; the error is a usage error (one line, names the parameter).
    pub fn new(axes: &[Axis], seeds: Option<u32>, duration_s: Option<f64>) -> Result<Self, String> {
        for (i, axis) in axes.iter().enumerate() {
            if axes[..i].iter().any(|a| a.param == axis.param) {
                return Err(format!(
                    "--param {}: given twice (list every value in one --param)",
                    axis.param
                ));
            }
        }
        let mut axes = axes.to_vec();
        if axes.iter().any(|a| a.param == Param::Seed) {
            if seeds.is_some() {
                return Err("--seeds and --param seed=…: give the seeds one way".to_owned());
            }
        } else {
            let seeds = seeds.unwrap_or(1);
            if seeds == 0 {
                return Err("--seeds 0: expected at least one seed".to_owned());
            }
            axes.push(Axis {
                param: Param::Seed,
                values: (0..seeds).map(f64::from).collect(),
            });
        }
        if let Some(d) = duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err(format!(
                "--duration {d}: expected a positive number of seconds"
            ));
        }
        let base = RunSettings {
            duration_s,
            ..RunSettings::default()
        };
        let mut points = vec![base];
        for axis in &axes {
            points = points
                .iter()
                .flat_map(|p| {
                    axis.values.iter().map(move |&v| {
                        let mut next = *p;
                        axis.param.set(&mut next, v);
                        next
                    })
                })
                .collect();
        }
        let points = points
            .into_iter()
            .enumerate()
            .map(|(index, settings)| GridPoint { index, settings })
            .collect();
        Ok(Self { axes, points })
    }

    /// The axes with two values or more, in the order given.
    pub fn swept(&self) -> impl Iterator<Item = &Axis> {
        self.axes.iter().filter(|a| a.values.len() > 1)
    }

    /// The settings every run shares (the axes with one value) as `name=value` pairs.
    pub fn common(&self) -> String {
        self.axes
            .iter()
            .filter(|a| a.values.len() == 1)
            .map(|a| format!("{}={}", a.param, a.param.format(a.values[0])))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The parameters that tell the runs apart: the seed and every parameter with two
    /// values or more, in [`Param::ALL`]'s order. The others are the sweep's common
    /// settings.
    pub fn varied(&self) -> Vec<Param> {
        Param::ALL
            .into_iter()
            .filter(|&p| {
                p == Param::Seed || self.axes.iter().any(|a| a.param == p && a.values.len() > 1)
            })
            .collect()
    }
}

/// The scene name of a sweep over generated rooms (`--param room=…`), in its CSV's rows
/// as `generated:N`, in its baseline and merge as this.
pub const ROOMS_SCENE: &str = "generated";

/// The scene a run of a sweep of `sweep_scene` drives: its room's `generated:N` when it
/// has one, else the sweep's scene.
pub fn run_scene_name(sweep_scene: &str, settings: &RunSettings) -> String {
    match settings.room {
        Some(room) => format!("{}{room}", scantwin_scenes::GENERATED_PREFIX),
        None => sweep_scene.to_owned(),
    }
}

/// `name=value` pairs of `params` in `settings` (those it has a value of): with
/// [`Grid::varied`], a run's name within its sweep and the key that matches it with its
/// baseline's run.
pub fn key(settings: &RunSettings, params: &[Param]) -> String {
    params
        .iter()
        .filter_map(|p| Some(format!("{}={}", p.name(), p.format(p.value(settings)?))))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_refuse_with_the_name() {
        let axis = parse_axis("slip=0, 0.05,0.1").unwrap();
        assert_eq!(axis.param, Param::Slip);
        assert_eq!(axis.values, vec![0.0, 0.05, 0.1]);
        assert_eq!(parse_axis("alpha=-0.0058").unwrap().values, vec![-0.0058]);
        let rooms = parse_axis("room=0..3").unwrap();
        assert_eq!(rooms.param, Param::Room);
        assert_eq!(rooms.values, vec![0.0, 1.0, 2.0], "the end excluded");
        assert_eq!(
            parse_axis("seed=7, 2..4").unwrap().values,
            vec![7.0, 2.0, 3.0],
            "lists and ranges mix"
        );
        assert_eq!(parse_axis("room=3,7").unwrap().values, vec![3.0, 7.0]);
        for (bad, says) in [
            ("slop=1", "unknown parameter `slop`"),
            ("slip", "expected NAME=V1"),
            ("slip=0,x", "slip: `x` is not a number"),
            ("slip=1", "slip: `1` is not a fraction"),
            ("seed=1.5", "seed: `1.5`"),
            ("imu_noise=-1", "imu_noise: `-1`"),
            ("gamma=nan", "gamma: `nan`"),
            ("lidar_noise=", "lidar_noise: ``"),
            ("room=4..4", "room: `4..4` is empty"),
            ("room=0..x", "room: `x`"),
            ("seed=-1..3", "seed: `-1`"),
            ("slip=0..1", "ranges A..B are for the integer parameters"),
            ("room=0..1000000", "at most 100000"),
        ] {
            let err = parse_axis(bad).unwrap_err();
            assert!(err.contains(says), "{bad}: {err}");
        }
    }

    #[test]
    fn grid_is_the_product_with_seeds_fastest() {
        let axes = [
            parse_axis("slip=0,0.1").unwrap(),
            parse_axis("imu_noise=1,2,3").unwrap(),
        ];
        let grid = Grid::new(&axes, Some(2), Some(3.0)).unwrap();
        assert_eq!(grid.points.len(), 12);
        let s = |i: usize| grid.points[i].settings;
        assert_eq!(
            (s(0).slip_fraction, s(0).imu_noise_scale, s(0).seed),
            (0.0, 1.0, 0)
        );
        assert_eq!(s(1).seed, 1);
        assert_eq!(s(2).imu_noise_scale, 2.0);
        assert_eq!(s(6).slip_fraction, 0.1);
        assert!(
            grid.points
                .iter()
                .all(|p| p.settings.duration_s == Some(3.0))
        );
        assert_eq!(grid.swept().count(), 3);
        let one = Grid::new(&[parse_axis("alpha=0.01").unwrap()], None, None).unwrap();
        assert_eq!(one.swept().count(), 0);
        assert_eq!(one.common(), "alpha=0.01 seed=0");
        assert_eq!(grid.varied(), [Param::Seed, Param::Slip, Param::ImuNoise]);
        assert_eq!(
            key(&s(7), &Param::ALL),
            "seed=1 alpha=0 beta=0 gamma=0 slip=0.1 lidar_noise=1 imu_noise=1",
            "no room: the sweep's scene"
        );
        assert_eq!(key(&s(7), &grid.varied()), "seed=1 slip=0.1 imu_noise=1");
        assert_eq!(Param::Room.cell(&s(7)), "");
    }

    #[test]
    fn a_room_axis_sets_each_runs_room() {
        let axes = [
            parse_axis("room=2..4").unwrap(),
            parse_axis("slip=0,0.02").unwrap(),
        ];
        let grid = Grid::new(&axes, None, Some(5.0)).unwrap();
        assert_eq!(grid.points.len(), 4);
        let rooms: Vec<Option<u64>> = grid.points.iter().map(|p| p.settings.room).collect();
        assert_eq!(rooms, [Some(2), Some(2), Some(3), Some(3)]);
        assert_eq!(grid.varied(), [Param::Room, Param::Seed, Param::Slip]);
        assert_eq!(
            key(&grid.points[3].settings, &grid.varied()),
            "room=3 seed=0 slip=0.02"
        );
        assert_eq!(Param::Room.cell(&grid.points[3].settings), "3");
    }

    #[test]
    fn grid_refuses_repeats_and_two_kinds_of_seeds() {
        let slip = parse_axis("slip=0").unwrap();
        assert!(Grid::new(&[slip.clone(), slip], None, None).is_err());
        let seeds = parse_axis("seed=3,4").unwrap();
        assert!(Grid::new(std::slice::from_ref(&seeds), Some(2), None).is_err());
        assert_eq!(Grid::new(&[seeds], None, None).unwrap().points.len(), 2);
        assert!(Grid::new(&[], Some(0), None).is_err());
        assert!(Grid::new(&[], None, Some(-1.0)).is_err());
    }
}
