//! What a sweep drives: one scene (`--scene`) for every run, or the generated room of
//! each run (`--param room=…`, the scene `generated:N` with its calibration drive).

use anyhow::{anyhow, bail};
use scantwin_scenes::{Scene, generated};

use crate::error::UsageError;
use crate::pipeline::{RunScene, RunSettings};
use crate::sweep::grid::{Grid, Param, ROOMS_SCENE};

/// The scenes of a sweep's runs, each with its calibration drive.
#[derive(Debug, Clone)]
pub struct SweepScenes {
    /// The sweep's scene name: `--scene`'s, or [`ROOMS_SCENE`] over generated rooms.
    pub name: String,
    /// Every run's scene with its room (`None`: the one scene of `--scene`), in the
    /// order of the rooms given; never empty.
    scenes: Vec<(Option<u64>, RunScene)>,
}

impl SweepScenes {
    /// The scenes of `grid`'s runs: `scene` (a built-in name, `generated:N` or a file)
    /// for all, or without it the generated room of each run's `room`. Giving neither or
    /// both is a usage error.
    pub fn new(scene: Option<&str>, grid: &Grid) -> anyhow::Result<Self> {
        let rooms = grid.axes.iter().find(|a| a.param == Param::Room);
        match (scene, rooms) {
            (Some(scene), None) => {
                let scene = Scene::resolve(scene)?;
                Ok(Self {
                    name: scene.name.clone(),
                    scenes: vec![(None, RunScene::new(scene))],
                })
            }
            (None, Some(axis)) => {
                let mut scenes: Vec<(Option<u64>, RunScene)> = Vec::new();
                for room in axis.values.iter().map(|&v| v as u64) {
                    if !scenes.iter().any(|(r, _)| *r == Some(room)) {
                        scenes.push((Some(room), RunScene::new(generated(room)?)));
                    }
                }
                if scenes.is_empty() {
                    return Err(UsageError("--param room=: no room".to_owned()).into());
                }
                Ok(Self {
                    name: ROOMS_SCENE.to_owned(),
                    scenes,
                })
            }
            (Some(scene), Some(_)) => Err(UsageError(format!(
                "--scene {scene} and --param room=…: give one (each room is the scene generated:N)"
            ))
            .into()),
            (None, None) => Err(UsageError(
                "sweep: give --scene, or --param room=… for generated rooms".to_owned(),
            )
            .into()),
        }
    }

    /// The scene a run with `settings` drives: its room's, or the one scene; an error
    /// for a room (or a lack of one) that is not this sweep's.
    pub fn of(&self, settings: &RunSettings) -> anyhow::Result<&RunScene> {
        self.scenes
            .iter()
            .find(|(room, _)| *room == settings.room)
            .map(|(_, scene)| scene)
            .ok_or_else(|| match settings.room {
                Some(room) => anyhow!("room {room} is not one of this sweep's"),
                None => anyhow!("a run without a room in a sweep over rooms"),
            })
    }

    /// The first run's scene (the one scene of `--scene`).
    pub fn first(&self) -> &RunScene {
        // `new` never leaves the list empty.
        &self.scenes[0].1
    }

    /// Every scene, in the order of their rooms.
    pub fn all(&self) -> impl Iterator<Item = &RunScene> {
        self.scenes.iter().map(|(_, scene)| scene)
    }

    /// The truth dimensions every run measures (the CSV's `dim_<NAME>_err_m` columns):
    /// the same names in every scene, or an error naming the scene that differs.
    pub fn dimension_names(&self) -> anyhow::Result<Vec<String>> {
        let names = |s: &RunScene| -> Vec<String> {
            s.scene
                .truth_dimensions()
                .into_iter()
                .map(|d| d.name)
                .collect()
        };
        let first = names(self.first());
        for run_scene in self.all() {
            if names(run_scene) != first {
                bail!(
                    "scene `{}` measures {}, `{}` measures {}: one CSV needs one set of dimensions",
                    run_scene.scene.name,
                    names(run_scene).join(", "),
                    self.first().scene.name,
                    first.join(", ")
                );
            }
        }
        Ok(first)
    }

    /// The scenes' definitions, for the grid's fingerprint: `scene <JSON>` of each
    /// (and `calibration <JSON>` of a calibration drive of its own), one a line.
    pub fn definition(&self) -> anyhow::Result<String> {
        let mut text = String::new();
        for run_scene in self.all() {
            text += &format!("scene {}\n", serde_json::to_string(&run_scene.scene)?);
            if let crate::pipeline::CalibrationDrive::Separate(drive) = &run_scene.calibration {
                text += &format!("calibration {}\n", serde_json::to_string(drive)?);
            }
        }
        Ok(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::CalibrationDrive;
    use crate::sweep::grid::parse_axis;

    #[test]
    fn rooms_or_one_scene_and_never_both_or_neither() {
        let rooms = Grid::new(&[parse_axis("room=2..4").unwrap()], None, None).unwrap();
        let scenes = SweepScenes::new(None, &rooms).unwrap();
        assert_eq!(scenes.name, ROOMS_SCENE);
        let names: Vec<&str> = rooms
            .points
            .iter()
            .map(|p| scenes.of(&p.settings).unwrap().scene.name.as_str())
            .collect();
        assert_eq!(names, ["generated:2", "generated:3"]);
        assert!(
            scenes
                .all()
                .all(|s| matches!(s.calibration, CalibrationDrive::Separate(_)))
        );
        assert_eq!(scenes.dimension_names().unwrap(), ["L1", "L2", "L3"]);

        let plain = Grid::new(&[], Some(2), None).unwrap();
        let one = SweepScenes::new(Some("calibration"), &plain).unwrap();
        assert_eq!(one.name, "calibration");
        assert_eq!(
            one.of(&plain.points[1].settings).unwrap().scene.name,
            "calibration"
        );
        assert!(scenes.of(&plain.points[0].settings).is_err(), "no room");
        for (scene, grid) in [(Some("calibration"), &rooms), (None, &plain)] {
            let err = SweepScenes::new(scene, grid).unwrap_err();
            assert!(err.downcast_ref::<UsageError>().is_some(), "{err}");
        }
    }
}
