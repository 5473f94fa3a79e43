//! The parameters a sweep varies, their values (`--param NAME=V1,V2,…`) and the grid of
//! runs: the cartesian product of every parameter's values and the seeds.

use std::fmt;

use crate::pipeline::RunSettings;

/// A parameter of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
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
    pub const ALL: [Param; 7] = [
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

    /// Parses one value, checking its range.
    fn parse_value(self, text: &str) -> Result<f64, String> {
        let bad = |expected: &str| format!("{}: `{text}` is not {expected}", self.name());
        if self == Param::Seed {
            let seed: u64 = text.parse().map_err(|_| bad("a seed (an integer ≥ 0)"))?;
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

    /// Its value in `settings`.
    pub fn value(self, settings: &RunSettings) -> f64 {
        match self {
            Param::Seed => settings.seed as f64,
            Param::Alpha => settings.mount_error.alpha_rad,
            Param::Beta => settings.mount_error.beta_rad,
            Param::Gamma => settings.mount_error.gamma_rad,
            Param::Slip => settings.slip_fraction,
            Param::LidarNoise => settings.lidar_noise_scale,
            Param::ImuNoise => settings.imu_noise_scale,
        }
    }

    fn set(self, settings: &mut RunSettings, value: f64) {
        match self {
            Param::Seed => settings.seed = value as u64,
            Param::Alpha => settings.mount_error.alpha_rad = value,
            Param::Beta => settings.mount_error.beta_rad = value,
            Param::Gamma => settings.mount_error.gamma_rad = value,
            Param::Slip => settings.slip_fraction = value,
            Param::LidarNoise => settings.lidar_noise_scale = value,
            Param::ImuNoise => settings.imu_noise_scale = value,
        }
    }

    /// `seed` as an integer, the others as Rust prints an `f64` (shortest exact form).
    pub fn format(self, value: f64) -> String {
        if self == Param::Seed {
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
            "`{text}`: expected NAME=V1,V2,… with NAME one of {}",
            known()
        ));
    };
    let name = name.trim();
    let param = Param::from_name(name)
        .ok_or_else(|| format!("unknown parameter `{name}` (known: {})", known()))?;
    let values = values
        .split(',')
        .map(|v| param.parse_value(v.trim()))
        .collect::<Result<Vec<f64>, String>>()?;
    Ok(Axis { param, values })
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

/// `name=value` pairs of `params` in `settings`: with [`Grid::varied`], a run's name
/// within its sweep and the key that matches it with its baseline's run.
pub fn key(settings: &RunSettings, params: &[Param]) -> String {
    params
        .iter()
        .map(|p| format!("{}={}", p.name(), p.format(p.value(settings))))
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
        for (bad, says) in [
            ("slop=1", "unknown parameter `slop`"),
            ("slip", "expected NAME=V1"),
            ("slip=0,x", "slip: `x` is not a number"),
            ("slip=1", "slip: `1` is not a fraction"),
            ("seed=1.5", "seed: `1.5`"),
            ("imu_noise=-1", "imu_noise: `-1`"),
            ("gamma=nan", "gamma: `nan`"),
            ("lidar_noise=", "lidar_noise: ``"),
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
            "seed=1 alpha=0 beta=0 gamma=0 slip=0.1 lidar_noise=1 imu_noise=1"
        );
        assert_eq!(key(&s(7), &grid.varied()), "seed=1 slip=0.1 imu_noise=1");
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
