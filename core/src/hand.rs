//! Hand models: where each finger sits on the hand and how long its three links are, and the finger's forward
//! kinematics.
//!
//! A [`HandModel`] holds five [`FingerModel`]s in the order thumb, index, middle, ring, little. It describes either
//! the operator's hand ([`HandModel::human`], scaled by one hand-length figure) or the robot's hand (the paper's
//! "virtual model", [`HandModel::robot_default`] or a hand file read with [`HandModel::from_toml_str`]).
//!
//! # Finger model
//! Each finger is a planar chain of three links in its **finger plane** (see [`crate::frame`]):
//! - the plane's origin is the finger's base [`FingerModel::base`] (MCP joint centre; thumb: CMC joint centre), in
//!   the hand frame, m;
//! - its polar axis is the unit vector [`FingerModel::straight`], the direction of the straightened finger
//!   (y of the finger plane);
//! - its flexion direction is the unit vector [`FingerModel::flexion`], orthogonal to `straight`, the direction in
//!   which the fingertip moves when the finger flexes (x of the finger plane, palmar for the long fingers);
//! - the plane's normal is `n = flexion × straight`.
//!
//! With flexion angles `q = [q1, q2, q3]` (rad, flexion positive) the fingertip in the finger plane is
//! `D_x = l1 sin a1 + l2 sin a2 + l3 sin a3`, `D_y = l1 cos a1 + l2 cos a2 + l3 cos a3` with the cumulative angles
//! `a1 = q1`, `a2 = q1 + q2`, `a3 = q1 + q2 + q3` (the paper's formula 2 is the case `q1 = q2 = q3 = θ`).
//!
//! **Spread** (ab/adduction, rad) turns the whole finger plane about the flexion axis at the base: the straight
//! direction becomes `cos σ · straight + sin σ · n`, the flexion direction stays. Positive spread turns the finger
//! towards `n`; for the default long fingers `n` is the hand frame's +z.
//!
//! # The thumb
//! The paper does not model the thumb, whose CMC joint has two degrees of freedom and is not planar. Here the thumb is
//! the same three-link planar chain: links metacarpal, proximal phalanx, distal phalanx (stored in
//! [`PhalanxLengths`] as `proximal`, `middle`, `distal`), joints CMC, MCP, IP, based at the CMC joint. Its finger
//! plane is a fixed opposition plane: the straightened thumb points distally, radially and a little palmar, and it
//! flexes across the palm towards the little finger. Spread moves that plane about the thumb's flexion axis. This is a
//! simplification: a real thumb's opposition also rotates the metacarpal about its long axis.
//!
//! # Handedness
//! The default models are a **left** hand (the paper's): the thumb lies on the hand frame's +z side. A right hand is
//! the mirror image, z → −z ([`HandModel::mirrored`]).

use serde::{Deserialize, Serialize};

use crate::frame::{FINGER_NAMES, N_FINGERS};

/// The lengths of one finger's three links, m.
///
/// For the long fingers: proximal, middle and distal phalanx (joint centre to joint centre; distal: DIP to the tip).
/// For the thumb: metacarpal (CMC to MCP), proximal phalanx (MCP to IP) and distal phalanx (IP to the tip).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhalanxLengths {
    /// First link (thumb: metacarpal), m.
    pub proximal: f64,
    /// Second link (thumb: proximal phalanx), m.
    pub middle: f64,
    /// Third link, ending at the fingertip, m.
    pub distal: f64,
}

impl PhalanxLengths {
    /// Lengths from three values, m; each must be finite and positive.
    pub fn new(proximal: f64, middle: f64, distal: f64) -> Result<Self, HandError> {
        let lengths = Self { proximal, middle, distal };
        lengths.validate(0)?;
        Ok(lengths)
    }

    /// The three lengths in order, m.
    pub fn as_array(&self) -> [f64; 3] {
        [self.proximal, self.middle, self.distal]
    }

    /// The length of the straightened finger, m.
    pub fn total(&self) -> f64 {
        self.proximal + self.middle + self.distal
    }

    /// Checks that every length is finite and positive; `finger` (0..5) only labels the error.
    pub fn validate(&self, finger: usize) -> Result<(), HandError> {
        for (phalanx, value) in [("proximal", self.proximal), ("middle", self.middle), ("distal", self.distal)] {
            if !value.is_finite() {
                return Err(HandError::NonFiniteLength { finger: finger_name(finger), phalanx, value });
            }
            if value <= 0.0 {
                return Err(HandError::NonPositiveLength { finger: finger_name(finger), phalanx, value });
            }
        }
        Ok(())
    }

    /// The fingertip in the finger plane, `[D_x, D_y]` (m), for joint flexion angles `q` (rad).
    ///
    /// `D_x` is along the flexion direction, `D_y` along the straightened finger; the origin is the finger's base.
    #[inline]
    pub fn tip_in_plane(&self, q: [f64; 3]) -> [f64; 2] {
        let a1 = q[0];
        let a2 = a1 + q[1];
        let a3 = a2 + q[2];
        let (s1, c1) = a1.sin_cos();
        let (s2, c2) = a2.sin_cos();
        let (s3, c3) = a3.sin_cos();
        [
            self.proximal * s1 + self.middle * s2 + self.distal * s3,
            self.proximal * c1 + self.middle * c2 + self.distal * c3,
        ]
    }
}

/// One finger of a hand model: its base, its finger plane and its link lengths.
///
/// Invariants (checked by [`FingerModel::validate`], established by [`FingerModel::new`]): every value finite,
/// lengths positive, `straight` and `flexion` unit vectors orthogonal to each other.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerModel {
    /// The finger's base (MCP joint centre; thumb: CMC joint centre) in the hand frame, m.
    pub base: [f64; 3],
    /// The link lengths, m.
    pub lengths: PhalanxLengths,
    /// Unit vector along the straightened finger at zero spread, in the hand frame (the finger plane's y axis).
    pub straight: [f64; 3],
    /// Unit vector of the flexion direction, orthogonal to `straight`, in the hand frame (the finger plane's x axis).
    pub flexion: [f64; 3],
}

/// Tolerance on the unit length and orthogonality of a finger's axes.
const AXIS_TOL: f64 = 1e-9;

impl FingerModel {
    /// A finger from its base (m), lengths (m) and two directions in the hand frame.
    ///
    /// `straight` and `flexion` need not be unit vectors: `straight` is normalised, and `flexion` is made orthogonal
    /// to it (Gram-Schmidt) and normalised. `finger` (0..5) only labels errors.
    pub fn new(
        finger: usize,
        base: [f64; 3],
        lengths: PhalanxLengths,
        straight: [f64; 3],
        flexion: [f64; 3],
    ) -> Result<Self, HandError> {
        let name = finger_name(finger);
        lengths.validate(finger)?;
        for (field, v) in [("base", base), ("straight", straight), ("flexion", flexion)] {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(HandError::NonFiniteVector { finger: name, field, value: v });
            }
        }
        let s_norm = norm(straight);
        if s_norm < 1e-12 {
            return Err(HandError::BadAxes { finger: name, reason: "straight direction is zero" });
        }
        let s = scale(straight, 1.0 / s_norm);
        let f_raw = sub(flexion, scale(s, dot(flexion, s)));
        let f_norm = norm(f_raw);
        if f_norm < 1e-9 * norm(flexion).max(1e-300) || f_norm < 1e-12 {
            return Err(HandError::BadAxes {
                finger: name,
                reason: "flexion direction is zero or parallel to the straight direction",
            });
        }
        let f = scale(f_raw, 1.0 / f_norm);
        Ok(Self { base, lengths, straight: s, flexion: f })
    }

    /// Checks the invariants; `finger` (0..5) only labels errors.
    pub fn validate(&self, finger: usize) -> Result<(), HandError> {
        let name = finger_name(finger);
        self.lengths.validate(finger)?;
        for (field, v) in [("base", self.base), ("straight", self.straight), ("flexion", self.flexion)] {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(HandError::NonFiniteVector { finger: name, field, value: v });
            }
        }
        if (norm(self.straight) - 1.0).abs() > AXIS_TOL || (norm(self.flexion) - 1.0).abs() > AXIS_TOL {
            return Err(HandError::BadAxes { finger: name, reason: "straight and flexion must be unit vectors" });
        }
        if dot(self.straight, self.flexion).abs() > AXIS_TOL {
            return Err(HandError::BadAxes { finger: name, reason: "straight and flexion must be orthogonal" });
        }
        Ok(())
    }

    /// The finger plane's normal `n = flexion × straight` (unit, hand frame).
    #[inline]
    pub fn normal(&self) -> [f64; 3] {
        cross(self.flexion, self.straight)
    }

    /// The fingertip in the finger plane, `[D_x, D_y]` (m), for flexion angles `q` (rad); spread does not change it.
    #[inline]
    pub fn tip_in_plane(&self, q: [f64; 3]) -> [f64; 2] {
        self.lengths.tip_in_plane(q)
    }

    /// Forward kinematics: the fingertip in the hand frame (m) for flexion angles `q` (rad) and spread (rad).
    ///
    /// Non-finite angles give non-finite coordinates.
    #[inline]
    pub fn fingertip(&self, q: [f64; 3], spread: f64) -> [f64; 3] {
        let [dx, dy] = self.tip_in_plane(q);
        let n = self.normal();
        let (ss, cs) = spread.sin_cos();
        let mut tip = self.base;
        for k in 0..3 {
            let y_axis = cs * self.straight[k] + ss * n[k];
            tip[k] += dx * self.flexion[k] + dy * y_axis;
        }
        tip
    }

    /// A point given in the hand frame (m), expressed in this finger's zero-spread frame:
    /// `[along flexion, along straight, along normal]` relative to the base, m.
    #[inline]
    pub fn to_finger_frame(&self, p: [f64; 3]) -> [f64; 3] {
        let d = sub(p, self.base);
        [dot(d, self.flexion), dot(d, self.straight), dot(d, self.normal())]
    }

    /// The same finger mirrored through the hand frame's x-y plane (z → −z).
    pub fn mirrored(&self) -> Self {
        let m = |v: [f64; 3]| [v[0], v[1], -v[2]];
        Self { base: m(self.base), lengths: self.lengths, straight: m(self.straight), flexion: m(self.flexion) }
    }
}

/// A hand: five fingers in the order thumb, index, middle, ring, little.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandModel {
    /// The fingers, thumb first.
    pub fingers: [FingerModel; N_FINGERS],
}

/// Buchholz et al. (1992) link lengths as fractions of the hand length, `[first, second, third]` per finger.
///
/// Thumb: metacarpal, proximal and distal phalanx. The long fingers' proximal fractions are from memory of the same
/// source (see `glove.md` §4.2); the middle and distal fractions were read from a model that cites it.
pub const BUCHHOLZ_RATIOS: [[f64; 3]; N_FINGERS] =
    [[0.251, 0.196, 0.158], [0.245, 0.143, 0.097], [0.266, 0.170, 0.108], [0.244, 0.165, 0.107], [0.204, 0.117, 0.093]];

/// The human finger bases in the hand frame as fractions of the hand length (left hand, thumb on +z).
///
/// The hand centre is midway between the wrist crease (y = −0.228) and the middle finger's MCP joint (y = 0.228),
/// which with the middle finger's 0.544 puts the middle fingertip one hand length from the wrist crease.
/// Neighbouring MCP joints are about 0.1 hand lengths apart; the thumb's CMC sits near the wrist on the radial side,
/// slightly palmar. These placements are plausible estimates, not measured anthropometry.
const HUMAN_BASES: [[f64; 3]; N_FINGERS] =
    [[0.03, -0.15, 0.10], [0.0, 0.215, 0.10], [0.0, 0.228, 0.0], [0.0, 0.215, -0.095], [0.0, 0.185, -0.18]];

/// The human thumb's straight direction (before normalisation): distal, radial and a little palmar.
const HUMAN_THUMB_STRAIGHT: [f64; 3] = [0.35, 0.8, 0.5];
/// The human thumb's flexion direction (before Gram-Schmidt): palmar and towards the little finger.
const HUMAN_THUMB_FLEXION: [f64; 3] = [0.7, 0.0, -0.7];

/// The hand file of the default robot hand, the one source of [`HandModel::robot_default`].
const ROBOT_DEFAULT_TOML: &str = include_str!("../../hands/robot-default.toml");

impl HandModel {
    /// A human (operator) left hand of the given hand length (wrist crease to the middle fingertip), m.
    ///
    /// Link lengths are [`BUCHHOLZ_RATIOS`] times the hand length; long fingers straighten along +y and flex towards
    /// +x; the thumb's plane is described in the module docs. Typical adult hand lengths are 0.17 to 0.21 m.
    pub fn human(hand_length_m: f64) -> Result<Self, HandError> {
        if !hand_length_m.is_finite() || hand_length_m <= 0.0 {
            return Err(HandError::BadHandLength(hand_length_m));
        }
        let hl = hand_length_m;
        let mut fingers = [FingerModel {
            base: [0.0; 3],
            lengths: PhalanxLengths { proximal: 1.0, middle: 1.0, distal: 1.0 },
            straight: [0.0, 1.0, 0.0],
            flexion: [1.0, 0.0, 0.0],
        }; N_FINGERS];
        for (i, finger) in fingers.iter_mut().enumerate() {
            let r = BUCHHOLZ_RATIOS[i];
            let lengths = PhalanxLengths::new(r[0] * hl, r[1] * hl, r[2] * hl)?;
            let base = scale(HUMAN_BASES[i], hl);
            let (straight, flexion) =
                if i == 0 { (HUMAN_THUMB_STRAIGHT, HUMAN_THUMB_FLEXION) } else { ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]) };
            *finger = FingerModel::new(i, base, lengths, straight, flexion)?;
        }
        Ok(Self { fingers })
    }

    /// The default robot hand (the paper's "virtual model"): `hands/robot-default.toml`, embedded at build time.
    ///
    /// A made-up anthropomorphic robot hand, about 10 % larger than a 0.19 m human hand, with relatively longer
    /// middle and distal links (about 1 : 0.7 : 0.53) as many robot fingers have. It is not a specific product.
    pub fn robot_default() -> Self {
        // The embedded file is checked by a unit test, so this cannot fail at run time.
        Self::from_toml_str(ROBOT_DEFAULT_TOML).expect("the embedded hands/robot-default.toml is valid")
    }

    /// Reads a hand file (TOML); see `hands/human-default.toml` for the format.
    ///
    /// The file holds five `[[finger]]` tables in the order thumb, index, middle, ring, little, each with `name`,
    /// `base` (m, hand frame), `lengths = [first, second, third]` (m), `straight` and `flexion` (directions in the
    /// hand frame; normalised and orthogonalised on load). Unknown keys are errors.
    pub fn from_toml_str(text: &str) -> Result<Self, HandError> {
        let file: HandFile = toml::from_str(text).map_err(|e| HandError::Parse(e.to_string()))?;
        if file.finger.len() != N_FINGERS {
            return Err(HandError::FingerCount(file.finger.len()));
        }
        let mut fingers = [Self::placeholder_finger(); N_FINGERS];
        for (i, entry) in file.finger.iter().enumerate() {
            if entry.name != FINGER_NAMES[i] {
                return Err(HandError::FingerOrder { index: i, expected: FINGER_NAMES[i], found: entry.name.clone() });
            }
            let [p, m, d] = entry.lengths;
            let lengths = PhalanxLengths { proximal: p, middle: m, distal: d };
            fingers[i] = FingerModel::new(i, entry.base, lengths, entry.straight, entry.flexion)?;
        }
        Ok(Self { fingers })
    }

    /// Writes this hand as a hand file (TOML) that [`HandModel::from_toml_str`] reads back.
    pub fn to_toml_string(&self) -> String {
        let file = HandFile {
            finger: self
                .fingers
                .iter()
                .enumerate()
                .map(|(i, f)| FingerEntry {
                    name: FINGER_NAMES[i].to_string(),
                    base: f.base,
                    lengths: f.lengths.as_array(),
                    straight: f.straight,
                    flexion: f.flexion,
                })
                .collect(),
        };
        toml::to_string(&file).expect("a hand of finite numbers serialises to TOML")
    }

    /// Checks every finger's invariants.
    pub fn validate(&self) -> Result<(), HandError> {
        self.fingers.iter().enumerate().try_for_each(|(i, f)| f.validate(i))
    }

    /// Forward kinematics of one finger: the fingertip in the hand frame (m), for flexion angles (rad, `[MCP, PIP,
    /// DIP]`, thumb `[CMC, MCP, IP]`) and spread (rad).
    ///
    /// # Panics
    /// If `finger_idx >= 5` (a programming error: finger indices come from the fixed finger order).
    #[inline]
    pub fn fingertip(&self, finger_idx: usize, flexion: [f64; 3], spread: f64) -> [f64; 3] {
        self.fingers[finger_idx].fingertip(flexion, spread)
    }

    /// The fingertip of one finger in its finger plane, `[D_x, D_y]` (m), for flexion angles (rad).
    ///
    /// # Panics
    /// If `finger_idx >= 5`.
    #[inline]
    pub fn fingertip_in_plane(&self, finger_idx: usize, flexion: [f64; 3]) -> [f64; 2] {
        self.fingers[finger_idx].tip_in_plane(flexion)
    }

    /// The same hand mirrored (z → −z): a left hand becomes a right hand and back.
    pub fn mirrored(&self) -> Self {
        Self { fingers: self.fingers.map(|f| f.mirrored()) }
    }

    fn placeholder_finger() -> FingerModel {
        FingerModel {
            base: [0.0; 3],
            lengths: PhalanxLengths { proximal: 1.0, middle: 1.0, distal: 1.0 },
            straight: [0.0, 1.0, 0.0],
            flexion: [1.0, 0.0, 0.0],
        }
    }
}

/// The on-disk shape of a hand file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct HandFile {
    finger: Vec<FingerEntry>,
}

/// One `[[finger]]` table of a hand file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FingerEntry {
    name: String,
    base: [f64; 3],
    lengths: [f64; 3],
    straight: [f64; 3],
    flexion: [f64; 3],
}

/// Why a hand model or hand file is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HandError {
    #[error("{finger}: {phalanx} length is not finite ({value})")]
    NonFiniteLength { finger: &'static str, phalanx: &'static str, value: f64 },
    #[error("{finger}: {phalanx} length must be positive, got {value} m")]
    NonPositiveLength { finger: &'static str, phalanx: &'static str, value: f64 },
    #[error("{finger}: {field} is not finite ({value:?})")]
    NonFiniteVector { finger: &'static str, field: &'static str, value: [f64; 3] },
    #[error("{finger}: {reason}")]
    BadAxes { finger: &'static str, reason: &'static str },
    #[error("hand length must be finite and positive, got {0} m")]
    BadHandLength(f64),
    #[error("a hand file needs exactly 5 [[finger]] tables (thumb, index, middle, ring, little), found {0}")]
    FingerCount(usize),
    #[error("finger {index} must be named {expected:?}, found {found:?} (order: thumb, index, middle, ring, little)")]
    FingerOrder { index: usize, expected: &'static str, found: String },
    #[error("hand file is not valid TOML for a hand: {0}")]
    Parse(String),
}

fn finger_name(i: usize) -> &'static str {
    FINGER_NAMES.get(i).copied().unwrap_or("finger")
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}

#[inline]
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const HUMAN_DEFAULT_TOML: &str = include_str!("../../hands/human-default.toml");

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
    }

    #[test]
    fn human_lengths_follow_buchholz() {
        let hand = HandModel::human(0.19).unwrap();
        let index = hand.fingers[1].lengths;
        // Hand-checked: 0.245, 0.143, 0.097 of 0.19 m.
        assert!((index.proximal - 0.04655).abs() < 1e-12);
        assert!((index.middle - 0.02717).abs() < 1e-12);
        assert!((index.distal - 0.01843).abs() < 1e-12);
        hand.validate().unwrap();
        // The middle fingertip lies one hand length from the wrist crease (y = -0.228 HL).
        let tip = hand.fingertip(2, [0.0; 3], 0.0);
        assert!(close(tip, [0.0, 0.228 * 0.19 + 0.544 * 0.19, 0.0], 1e-12), "{tip:?}");
        assert!((tip[1] + 0.228 * 0.19 - 0.19).abs() < 1e-12);
    }

    /// Hand-checked forward kinematics of a unit finger (lengths 1, 1, 1 m at the origin).
    #[test]
    fn fingertip_table() {
        let unit = FingerModel::new(
            1,
            [0.0; 3],
            PhalanxLengths::new(1.0, 1.0, 1.0).unwrap(),
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
        )
        .unwrap();
        let h = std::f64::consts::FRAC_PI_2;
        let cases: [([f64; 3], f64, [f64; 3]); 6] = [
            ([0.0; 3], 0.0, [0.0, 3.0, 0.0]),
            ([h, 0.0, 0.0], 0.0, [3.0, 0.0, 0.0]),
            ([0.0, h, 0.0], 0.0, [2.0, 1.0, 0.0]),
            ([0.0, 0.0, h], 0.0, [1.0, 2.0, 0.0]),
            ([h, h, 0.0], 0.0, [1.0, -2.0, 0.0]),
            // Spread turns the plane about x towards n = x × y = +z.
            ([0.0; 3], h, [0.0, 0.0, 3.0]),
        ];
        for (q, spread, want) in cases {
            let got = unit.fingertip(q, spread);
            assert!(close(got, want, 1e-12), "q {q:?} spread {spread}: got {got:?}, want {want:?}");
        }
    }

    #[test]
    fn spread_keeps_the_plane_coordinates() {
        let hand = HandModel::human(0.18).unwrap();
        for (i, f) in hand.fingers.iter().enumerate() {
            let q = [0.4, 0.7, 0.3];
            let [dx, dy] = hand.fingertip_in_plane(i, q);
            let tip = f.fingertip(q, 0.3);
            let local = f.to_finger_frame(tip);
            assert!((local[0] - dx).abs() < 1e-12);
            assert!((local[1] - dy * 0.3f64.cos()).abs() < 1e-12);
            assert!((local[2] - dy * 0.3f64.sin()).abs() < 1e-12);
        }
    }

    fn hands_close(a: &HandModel, b: &HandModel, tol: f64) -> bool {
        a.fingers.iter().zip(&b.fingers).all(|(a, b)| {
            close(a.base, b.base, tol)
                && close(a.straight, b.straight, tol)
                && close(a.flexion, b.flexion, tol)
                && close(a.lengths.as_array(), b.lengths.as_array(), tol)
        })
    }

    #[test]
    fn shipped_human_file_matches_the_formula() {
        let from_file = HandModel::from_toml_str(HUMAN_DEFAULT_TOML).unwrap();
        assert!(hands_close(&from_file, &HandModel::human(0.19).unwrap(), 1e-12));
        assert!(!hands_close(&from_file, &HandModel::human(0.18).unwrap(), 1e-4));
    }

    #[test]
    fn robot_default_parses_and_round_trips() {
        let robot = HandModel::robot_default();
        robot.validate().unwrap();
        let again = HandModel::from_toml_str(&robot.to_toml_string()).unwrap();
        // Re-normalising a unit vector may change its last bit, so compare with a tolerance.
        assert!(hands_close(&robot, &again, 1e-15));
        assert_ne!(robot, HandModel::human(0.19).unwrap());
    }

    #[test]
    fn mirrored_twice_is_identity() {
        let hand = HandModel::human(0.19).unwrap();
        assert!(hand.mirrored().fingers[0].base[2] < 0.0);
        assert_eq!(hand.mirrored().mirrored(), hand);
        hand.mirrored().validate().unwrap();
    }

    #[test]
    fn bad_inputs_give_errors() {
        assert!(matches!(PhalanxLengths::new(f64::NAN, 1.0, 1.0), Err(HandError::NonFiniteLength { .. })));
        assert!(matches!(PhalanxLengths::new(1.0, f64::INFINITY, 1.0), Err(HandError::NonFiniteLength { .. })));
        assert!(matches!(PhalanxLengths::new(1.0, 1.0, 0.0), Err(HandError::NonPositiveLength { .. })));
        assert!(matches!(PhalanxLengths::new(-0.01, 1.0, 1.0), Err(HandError::NonPositiveLength { .. })));
        assert!(matches!(HandModel::human(0.0), Err(HandError::BadHandLength(_))));
        assert!(matches!(HandModel::human(f64::NAN), Err(HandError::BadHandLength(_))));
        let l = PhalanxLengths::new(1.0, 1.0, 1.0).unwrap();
        assert!(matches!(
            FingerModel::new(1, [0.0; 3], l, [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]),
            Err(HandError::BadAxes { .. })
        ));
        assert!(matches!(FingerModel::new(1, [0.0; 3], l, [0.0; 3], [1.0, 0.0, 0.0]), Err(HandError::BadAxes { .. })));
        assert!(matches!(
            FingerModel::new(1, [f64::NAN, 0.0, 0.0], l, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
            Err(HandError::NonFiniteVector { .. })
        ));
        let mut bad = HandModel::human(0.19).unwrap();
        bad.fingers[3].straight = [0.0, 2.0, 0.0];
        assert!(matches!(bad.validate(), Err(HandError::BadAxes { finger: "ring", .. })));
    }

    #[test]
    fn bad_hand_files_give_errors() {
        assert!(matches!(HandModel::from_toml_str("not toml ["), Err(HandError::Parse(_))));
        assert!(matches!(HandModel::from_toml_str("finger = []"), Err(HandError::FingerCount(0))));
        let swapped = HUMAN_DEFAULT_TOML.replacen("\"thumb\"", "\"index\"", 1);
        assert!(matches!(HandModel::from_toml_str(&swapped), Err(HandError::FingerOrder { index: 0, .. })));
        let unknown = format!("{HUMAN_DEFAULT_TOML}\nextra = 1\n");
        assert!(matches!(HandModel::from_toml_str(&unknown), Err(HandError::Parse(_))));
        let negative = HandModel::human(0.19).unwrap().to_toml_string().replacen("lengths = [", "lengths = [-", 1);
        assert!(matches!(
            HandModel::from_toml_str(&negative),
            Err(HandError::NonPositiveLength { finger: "thumb", .. })
        ));
    }

    proptest! {
        /// Forward kinematics keeps the fingertip at the in-plane distance from the base whatever the spread, inside
        /// the straight finger's reach, and in the spread-turned plane.
        #[test]
        fn fingertip_geometry(
            finger_idx in 0usize..5,
            q in proptest::array::uniform3(-0.3f64..1.9),
            spread in -0.6f64..0.6,
            hand_length in 0.15f64..0.23,
        ) {
            let hand = HandModel::human(hand_length).unwrap();
            let f = &hand.fingers[finger_idx];
            let tip = hand.fingertip(finger_idx, q, spread);
            let [dx, dy] = hand.fingertip_in_plane(finger_idx, q);
            let local = f.to_finger_frame(tip);
            let r = (local[0] * local[0] + local[1] * local[1] + local[2] * local[2]).sqrt();
            prop_assert!((r - dx.hypot(dy)).abs() < 1e-12);
            prop_assert!(r <= f.lengths.total() + 1e-12);
            prop_assert!((local[0] - dx).abs() < 1e-12);
            // Out of the plane: the normal component is dy·sin(spread), the straight one dy·cos(spread).
            prop_assert!((local[2] * spread.cos() - local[1] * spread.sin()).abs() < 1e-12);
        }
    }
}
