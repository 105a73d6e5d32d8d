//! The collision guard's flags, shared by `plan`, `bridge`, `demo` and `robot`: on by default with the robot
//! preset's scene, `--scene FILE` for another scene, `--no-guard` to opt out.

use std::path::PathBuf;

use anyhow::Context;
use teleglove_core::collision::Scene;
use teleglove_core::pipeline::SafetyConfig;
use teleglove_core::robot::Robot;

/// The scene file at `path`, if given (an error names the file).
pub fn read_scene(path: Option<&std::path::Path>) -> anyhow::Result<Option<Scene>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let scene = Scene::from_toml_str(&text).with_context(|| format!("scene {}", path.display()))?;
    Ok(Some(scene))
}

/// How the collision guard runs.
#[derive(Debug, Clone, clap::Args)]
pub struct GuardArgs {
    /// Run without the collision guard (by default no commanded row comes closer than 20 mm between two links,
    /// the hand, the robot's body, the table of the robot preset's scene or the obstacles of `--scene`).
    #[arg(long, conflicts_with = "scene")]
    pub no_guard: bool,
    /// The obstacles around the robot: a scene file (TOML: planes, boxes, spheres and capsules in the robot's
    /// base frame, as `robots/<name>.scene.toml`). Default: the robot preset's scene.
    #[arg(long)]
    pub scene: Option<PathBuf>,
}

impl GuardArgs {
    /// The scene of `--scene`, if given.
    pub fn scene(&self) -> anyhow::Result<Option<Scene>> {
        read_scene(self.scene.as_deref())
    }

    /// The guard of `robot`: none with `--no-guard`; the scene of `--scene`; else the preset's (none for a
    /// robot without a collision model).
    pub fn safety(&self, robot: &Robot) -> anyhow::Result<Option<SafetyConfig>> {
        if self.no_guard {
            return Ok(None);
        }
        match self.scene()? {
            Some(scene) => Ok(Some(SafetyConfig::new(scene))),
            None => Ok(teleglove_core::pipeline::guard_of_preset(robot)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(name: &str) -> Robot {
        Robot::preset(name).unwrap()
    }

    /// The guard is on by default with the preset's scene; `--scene` replaces the scene with the file's;
    /// `--no-guard` opts out; a missing or malformed file is an error naming it.
    #[test]
    fn the_guard_is_on_by_default_and_takes_a_scene_file() {
        let default = GuardArgs { no_guard: false, scene: None };
        let safety = default.safety(&robot("iiwa14")).unwrap().expect("on by default");
        assert_eq!(safety.scene, Scene::preset("iiwa14").unwrap());

        let dir = std::env::temp_dir().join(format!("teleglove-guard-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("cell.scene.toml");
        std::fs::write(&file, "[[sphere]]\nname = \"lamp\"\ncenter = [0.5, 0.0, 0.6]\nradius = 0.05\n").unwrap();
        let with_file = GuardArgs { no_guard: false, scene: Some(file.clone()) };
        let safety = with_file.safety(&robot("panda")).unwrap().unwrap();
        assert_eq!(safety.scene.sphere.len(), 1);
        assert!(safety.scene.plane.is_empty(), "the file replaces the preset's scene");

        assert!(GuardArgs { no_guard: true, scene: None }.safety(&robot("paper")).unwrap().is_none());

        std::fs::write(&file, "[[sphere]]\ncentre = [0.5, 0.0, 0.6]\n").unwrap();
        let err = with_file.safety(&robot("panda")).unwrap_err();
        assert!(format!("{err:#}").contains("cell.scene.toml"), "{err:#}");
        let missing = GuardArgs { no_guard: false, scene: Some(dir.join("missing.toml")) };
        assert!(format!("{:#}", missing.safety(&robot("panda")).unwrap_err()).contains("missing.toml"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
