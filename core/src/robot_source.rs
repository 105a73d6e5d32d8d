//! The one rule by which every face of teleglove names a robot (`ik`, `plan`, `bridge`, `demo`, `view`, `robot`,
//! the FMU's `robot` parameter):
//!
//! - a path ending in `.toml` is a robot file (`robots/*.toml` is the format);
//! - a path ending in `.urdf` is a URDF, whose arm is the chain from `base_link` to `tip_link` (both required), with
//!   the hand of the `paper` preset (a URDF arm carries no finger model of ours);
//! - anything else is a preset name (`paper`, `iiwa14`, `panda`), or an arm of a body preset, `<body>/<arm>`
//!   (`ar601/left`, `ar601/right`: see [`crate::robot::Body`]).
//!
//! A spec is only parsed here; reading the file is the caller's ([`RobotSource::load`] takes a reader), so that core
//! stays free of I/O and the FMU can resolve a relative path against its `resources/` directory.

use std::path::{Path, PathBuf};

use crate::{
    robot::{BODY_PRESETS, Body, PRESETS, Robot, RobotError},
    urdf::{UrdfError, UrdfOptions, chain_from_urdf, collision_from_urdf},
};

/// Where a robot comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotSource {
    /// A preset by name.
    Preset(String),
    /// A robot file (TOML).
    File(PathBuf),
    /// A URDF and the two links that bound the arm's chain.
    Urdf { path: PathBuf, base_link: String, tip_link: String },
}

/// Why a robot spec cannot be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{spec:?} is not a robot: give a preset ({presets}), a robot file `*.toml` or a URDF `*.urdf`")]
    Unknown { spec: String, presets: String },
    #[error("the URDF {path:?} needs --base-link and --tip-link (the arm's first and last link)")]
    UrdfLinks { path: PathBuf },
    #[error("--base-link/--tip-link are for a URDF robot, not {spec:?}")]
    LinksWithoutUrdf { spec: String },
    #[error("cannot read {path:?}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("robot {spec:?}: {source}")]
    Robot { spec: String, source: RobotError },
    #[error("URDF {path:?}: {source}")]
    Urdf { path: PathBuf, source: UrdfError },
}

impl RobotSource {
    /// Parses a spec by the rule above; `base_link`/`tip_link` go with a URDF only.
    pub fn parse(spec: &str, base_link: Option<&str>, tip_link: Option<&str>) -> Result<RobotSource, LoadError> {
        let path = Path::new(spec);
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match (ext.as_deref(), base_link, tip_link) {
            (Some("urdf"), Some(base), Some(tip)) => {
                Ok(RobotSource::Urdf { path: path.into(), base_link: base.into(), tip_link: tip.into() })
            }
            (Some("urdf"), _, _) => Err(LoadError::UrdfLinks { path: path.into() }),
            (_, Some(_), _) | (_, _, Some(_)) => Err(LoadError::LinksWithoutUrdf { spec: spec.into() }),
            (Some("toml"), None, None) => Ok(RobotSource::File(path.into())),
            _ if preset_names().iter().any(|name| name == spec) => Ok(RobotSource::Preset(spec.into())),
            _ => Err(LoadError::Unknown { spec: spec.into(), presets: preset_names().join(", ") }),
        }
    }

    /// Builds the robot, reading files through `read`.
    pub fn load(&self, read: &dyn Fn(&Path) -> std::io::Result<String>) -> Result<Robot, LoadError> {
        let read_file = |path: &Path| read(path).map_err(|source| LoadError::Read { path: path.into(), source });
        match self {
            RobotSource::Preset(name) => {
                Robot::preset(name).map_err(|source| LoadError::Robot { spec: name.clone(), source })
            }
            RobotSource::File(path) => Robot::from_toml_str(&read_file(path)?)
                .map_err(|source| LoadError::Robot { spec: path.display().to_string(), source }),
            RobotSource::Urdf { path, base_link, tip_link } => {
                let text = read_file(path)?;
                let arm = chain_from_urdf(&text, base_link, tip_link, &UrdfOptions::default())
                    .map_err(|source| LoadError::Urdf { path: path.clone(), source })?;
                let hand_of =
                    Robot::preset("paper").map_err(|source| LoadError::Robot { spec: "paper".into(), source })?;
                let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("urdf").to_owned();
                // The collision geometry is the URDF's own `<collision>` shapes (meshes skipped), not the paper's.
                let collision = collision_from_urdf(&text, base_link, tip_link)
                    .map_err(|source| LoadError::Urdf { path: path.clone(), source })?
                    .spec;
                Ok(Robot { name, arm, collision, ..hand_of })
            }
        }
    }
}

/// Every preset name: the single-arm presets, then every arm of every body preset as `<body>/<arm>`.
pub fn preset_names() -> Vec<String> {
    let mut names: Vec<String> = PRESETS.iter().map(|(n, _)| n.to_string()).collect();
    for (body, _) in BODY_PRESETS {
        if let Ok(b) = Body::preset(body) {
            names.extend(b.arms().iter().map(|a| format!("{body}/{}", a.name)));
        }
    }
    names
}

/// [`RobotSource::parse`] then [`RobotSource::load`].
pub fn load_robot(
    spec: &str,
    base_link: Option<&str>,
    tip_link: Option<&str>,
    read: &dyn Fn(&Path) -> std::io::Result<String>,
) -> Result<Robot, LoadError> {
    RobotSource::parse(spec, base_link, tip_link)?.load(read)
}

#[cfg(test)]
mod tests {
    use super::*;

    const URDF: &str = r#"<robot name="two">
  <link name="base"/><link name="l1"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tip"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
</robot>"#;

    fn read(path: &Path) -> std::io::Result<String> {
        match path.to_str() {
            Some("arms/iiwa.toml") => Ok(crate::robot::PRESETS[1].1.to_owned()),
            Some("two.urdf") => Ok(URDF.to_owned()),
            _ => Err(std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")),
        }
    }

    /// The one rule, as a table: spec, base and tip links, the robot's arm joints (or the error's start).
    #[test]
    fn every_face_names_a_robot_by_one_rule() {
        type Case = (&'static str, Option<&'static str>, Option<&'static str>, Result<usize, &'static str>);
        let cases: [Case; 13] = [
            ("paper", None, None, Ok(7)),
            ("ar601/left", None, None, Ok(7)),
            ("ar601/right", None, None, Ok(7)),
            ("ar601/middle", None, None, Err("\"ar601/middle\" is not a robot")),
            ("iiwa14", None, None, Ok(7)),
            ("panda", None, None, Ok(7)),
            ("arms/iiwa.toml", None, None, Ok(7)),
            ("two.urdf", Some("base"), Some("tip"), Ok(2)),
            ("two.urdf", Some("base"), None, Err("the URDF")),
            ("iiwa14", Some("base"), Some("tip"), Err("--base-link")),
            ("missing.toml", None, None, Err("cannot read")),
            ("ur5", None, None, Err("\"ur5\" is not a robot")),
            ("two.urdf", Some("base"), Some("nowhere"), Err("URDF")),
        ];
        for (spec, base, tip, expected) in cases {
            let got = load_robot(spec, base, tip, &read);
            match (got, expected) {
                (Ok(robot), Ok(dof)) => assert_eq!(robot.arm.dof(), dof, "{spec}"),
                (Err(e), Err(start)) => assert!(e.to_string().starts_with(start), "{spec}: {e}"),
                (got, expected) => panic!("{spec}: got {:?}, expected {expected:?}", got.map(|r| r.arm.dof())),
            }
        }
    }
}
