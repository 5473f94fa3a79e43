//! Shards of a sweep (`sweep --shard K/N`): fixed slices of the grid that run apart and
//! merge back (`sweep merge`) into what the sweep run in one piece writes.
//!
//! Run `i` of the grid belongs to shard `i mod N`, whatever machine runs it: a run keeps
//! its index, parameters and seed, so its numbers do not depend on the cut. A shard CSV
//! is the sweep's CSV with four columns in front that identify the grid
//! (docs/sweep-shard-csv.md): `grid` (the fingerprint), `shard` (`K/N`), `axes` (the
//! grid's parameters and values) and `duration_s`.

use std::fmt;

use crate::sweep::grid::{Grid, parse_axis};
use crate::sweep::scenes::SweepScenes;

/// The identity columns of a shard CSV, before the sweep's own.
pub const IDENTITY_COLUMNS: [&str; 4] = ["grid", "shard", "axes", "duration_s"];

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Shard {
    /// K, from 0.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl Shard {
    /// The shard of `count` that holds run `run`.
    pub fn of_run(run: usize, count: usize) -> Self {
        Self {
            index: run % count,
            count,
        }
    }

    /// Whether run `run` is in this shard.
    pub fn holds(&self, run: usize) -> bool {
        run % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Parses `K/N` (0 ≤ K < N): the clap value parser of `--shard` and the `shard` cell.
pub fn parse_shard(text: &str) -> Result<Shard, String> {
    let bad = || format!("`{text}`: expected K/N with 0 ≤ K < N (K counts from 0)");
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let index: usize = k.trim().parse().map_err(|_| bad())?;
    let count: usize = n.trim().parse().map_err(|_| bad())?;
    if index >= count {
        return Err(bad());
    }
    Ok(Shard { index, count })
}

/// What identifies a grid across machines: its axes, its duration and a fingerprint of
/// both with the scene's definition and the program's version.
#[derive(Debug, Clone, PartialEq)]
pub struct GridIdentity {
    /// 16 hex digits.
    pub fingerprint: String,
    /// The axes as `name=v1,v2 name=…` (seed included), in the grid's order.
    pub axes: String,
    /// The runs' simulated time, s (`None`: the scene's whole plan).
    pub duration_s: Option<f64>,
}

impl GridIdentity {
    /// The identity of `grid` on `scenes`.
    pub fn of(scenes: &SweepScenes, grid: &Grid) -> anyhow::Result<Self> {
        let axes = axes_text(grid);
        let duration_s = grid.points.first().and_then(|p| p.settings.duration_s);
        let definition = format!(
            "scantwin {}\n{}axes {axes}\nduration_s {}\n",
            env!("CARGO_PKG_VERSION"),
            scenes.definition()?,
            duration_text(duration_s),
        );
        Ok(Self {
            fingerprint: format!("{:016x}", fnv1a64(definition.as_bytes())),
            axes,
            duration_s,
        })
    }

    /// The grid these axes and this duration make (as `sweep` made it).
    pub fn grid(&self) -> Result<Grid, String> {
        let axes = self
            .axes
            .split_whitespace()
            .map(parse_axis)
            .collect::<Result<Vec<_>, String>>()?;
        Grid::new(&axes, None, self.duration_s)
    }
}

/// The `duration_s` cell: the number, or empty for the whole plan.
pub fn duration_text(duration_s: Option<f64>) -> String {
    duration_s.map_or_else(String::new, |d| format!("{d}"))
}

/// The grid's axes as `--param` values joined by spaces, every value in its shortest
/// exact form (so that [`parse_axis`] gives the same numbers back).
fn axes_text(grid: &Grid) -> String {
    grid.axes
        .iter()
        .map(|axis| {
            let values: Vec<String> = axis.values.iter().map(|&v| axis.param.format(v)).collect();
            format!("{}={}", axis.param, values.join(","))
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// 64-bit FNV-1a: a fingerprint that is the same on every machine and build.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_slice_the_runs_modulo_n() {
        let shard = parse_shard("1/4").unwrap();
        assert_eq!((shard.index, shard.count), (1, 4));
        assert_eq!(shard.to_string(), "1/4");
        assert!(shard.holds(1) && shard.holds(5) && !shard.holds(4));
        assert_eq!(Shard::of_run(6, 4), parse_shard("2/4").unwrap());
        for bad in ["4/4", "1", "-1/4", "a/4", "0/0", "1/4/2"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_identity_gives_the_grid_back_and_tells_grids_apart() {
        let axes = [
            parse_axis("slip=0,0.03").unwrap(),
            parse_axis("alpha=-0.0058").unwrap(),
        ];
        let grid = Grid::new(&axes, Some(3), Some(2.5)).unwrap();
        let scene = SweepScenes::new(Some("calibration"), &grid).unwrap();
        let identity = GridIdentity::of(&scene, &grid).unwrap();
        assert_eq!(identity.axes, "slip=0,0.03 alpha=-0.0058 seed=0,1,2");
        assert_eq!(identity.fingerprint.len(), 16);
        assert_eq!(identity.grid().unwrap(), grid);
        let other = Grid::new(&axes, Some(3), Some(3.0)).unwrap();
        assert_ne!(
            GridIdentity::of(&scene, &other).unwrap().fingerprint,
            identity.fingerprint
        );
        let lab = SweepScenes::new(Some("lab"), &grid).unwrap();
        assert_ne!(
            GridIdentity::of(&lab, &grid).unwrap().fingerprint,
            identity.fingerprint
        );
        // Over rooms, the rooms (and their calibration drives) are in the fingerprint.
        let over = |rooms: &str| {
            let grid = Grid::new(&[parse_axis(rooms).unwrap()], None, None).unwrap();
            let scenes = SweepScenes::new(None, &grid).unwrap();
            let identity = GridIdentity::of(&scenes, &grid).unwrap();
            assert_eq!(identity.grid().unwrap(), grid);
            identity.fingerprint
        };
        assert_ne!(over("room=0..2"), over("room=1..3"));
        // Published FNV-1a 64 test vector.
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
