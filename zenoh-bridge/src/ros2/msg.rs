//! The ROS 2 messages teleglove publishes, with their CDR encoding and decoding.
//!
//! Field order and types follow the `.msg` definitions of ROS 2 Jazzy (unchanged since Humble):
//! `builtin_interfaces/msg/{Time,Duration}`, `std_msgs/msg/Header`, `sensor_msgs/msg/JointState`,
//! `trajectory_msgs/msg/{JointTrajectory,JointTrajectoryPoint}`, `std_msgs/msg/Float64MultiArray` (with
//! `std_msgs/msg/{MultiArrayLayout,MultiArrayDimension}`).

use super::Ros2Error;
use super::cdr::{CdrReader, CdrWriter};

const NANOS_PER_SEC: u32 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the Unix epoch (or of the robot's clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Whole seconds, s.
    pub sec: i32,
    /// Nanoseconds inside the second, in `0..1_000_000_000`.
    pub nanosec: u32,
}

/// `builtin_interfaces/msg/Duration`: a signed span of time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Duration {
    /// Whole seconds, s.
    pub sec: i32,
    /// Nanoseconds added to `sec`, in `0..1_000_000_000`.
    pub nanosec: u32,
}

fn split_nanos(total_ns: i64) -> Result<(i32, u32), Ros2Error> {
    let sec = total_ns.div_euclid(i64::from(NANOS_PER_SEC));
    let nanosec = total_ns.rem_euclid(i64::from(NANOS_PER_SEC)) as u32;
    let sec = i32::try_from(sec).map_err(|_| Ros2Error::TimeOutOfRange { seconds: sec as f64 })?;
    Ok((sec, nanosec))
}

fn split_secs(seconds: f64) -> Result<(i32, u32), Ros2Error> {
    if !seconds.is_finite() || seconds.abs() > f64::from(i32::MAX) {
        return Err(Ros2Error::TimeOutOfRange { seconds });
    }
    split_nanos((seconds * 1e9).round() as i64)
}

impl Time {
    /// A time from nanoseconds since the epoch; fails past the `i32` seconds of the message (year 2038).
    pub fn from_nanos(total_ns: i64) -> Result<Self, Ros2Error> {
        split_nanos(total_ns).map(|(sec, nanosec)| Self { sec, nanosec })
    }

    /// A time from seconds (s), rounded to the nanosecond; fails on a non-finite or out-of-range value.
    pub fn from_secs_f64(seconds: f64) -> Result<Self, Ros2Error> {
        split_secs(seconds).map(|(sec, nanosec)| Self { sec, nanosec })
    }

    /// The time in nanoseconds.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * i64::from(NANOS_PER_SEC) + i64::from(self.nanosec)
    }

    fn write(&self, w: &mut CdrWriter) -> Result<(), Ros2Error> {
        check_nanosec(self.nanosec)?;
        w.i32(self.sec);
        w.u32(self.nanosec);
        Ok(())
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, Ros2Error> {
        Ok(Self { sec: r.i32()?, nanosec: check_nanosec(r.u32()?)? })
    }
}

impl Duration {
    /// A duration from nanoseconds.
    pub fn from_nanos(total_ns: i64) -> Result<Self, Ros2Error> {
        split_nanos(total_ns).map(|(sec, nanosec)| Self { sec, nanosec })
    }

    /// A duration from seconds (s), rounded to the nanosecond.
    pub fn from_secs_f64(seconds: f64) -> Result<Self, Ros2Error> {
        split_secs(seconds).map(|(sec, nanosec)| Self { sec, nanosec })
    }

    /// The duration in seconds, s.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    fn write(&self, w: &mut CdrWriter) -> Result<(), Ros2Error> {
        check_nanosec(self.nanosec)?;
        w.i32(self.sec);
        w.u32(self.nanosec);
        Ok(())
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, Ros2Error> {
        Ok(Self { sec: r.i32()?, nanosec: check_nanosec(r.u32()?)? })
    }
}

fn check_nanosec(nanosec: u32) -> Result<u32, Ros2Error> {
    if nanosec >= NANOS_PER_SEC {
        return Err(Ros2Error::BadNanosec { nanosec });
    }
    Ok(nanosec)
}

/// `std_msgs/msg/Header`: when the data was valid and in which frame.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// Time stamp of the data.
    pub stamp: Time,
    /// Coordinate frame of the data (empty for joint values).
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) -> Result<(), Ros2Error> {
        self.stamp.write(w)?;
        w.string(&self.frame_id)
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, Ros2Error> {
        Ok(Self { stamp: Time::read(r)?, frame_id: r.string()? })
    }
}

/// `sensor_msgs/msg/JointState`: one position (rad or m), velocity (rad/s or m/s) and effort (N·m or N) per named
/// joint; each of the three arrays is either empty or as long as `name`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// The header; `stamp` is when the values hold.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Joint positions, rad (revolute) or m (prismatic).
    pub position: Vec<f64>,
    /// Joint velocities, rad/s or m/s.
    pub velocity: Vec<f64>,
    /// Joint efforts, N·m or N.
    pub effort: Vec<f64>,
}

/// Checks that `values` is empty or as long as the names, and that every value is finite.
fn check_values(field: &'static str, values: &[f64], n_names: usize, allow_empty: bool) -> Result<(), Ros2Error> {
    if !(values.len() == n_names || allow_empty && values.is_empty()) {
        return Err(Ros2Error::LengthMismatch { field, len: values.len(), expected: n_names });
    }
    if let Some(index) = values.iter().position(|v| !v.is_finite()) {
        return Err(Ros2Error::NotFinite { field, index, value: values[index] });
    }
    Ok(())
}

impl JointState {
    /// Checks the message: every array empty or as long as `name`, every value finite.
    pub fn validate(&self) -> Result<(), Ros2Error> {
        let n = self.name.len();
        check_values("position", &self.position, n, true)?;
        check_values("velocity", &self.velocity, n, true)?;
        check_values("effort", &self.effort, n, true)
    }

    /// The CDR bytes of the message, encapsulation header included; fails on an invalid message.
    pub fn to_cdr(&self) -> Result<Vec<u8>, Ros2Error> {
        self.validate()?;
        let mut w = CdrWriter::new();
        self.header.write(&mut w)?;
        w.strings(&self.name)?;
        w.f64s(&self.position)?;
        w.f64s(&self.velocity)?;
        w.f64s(&self.effort)?;
        Ok(w.finish())
    }

    /// Decodes a message from CDR bytes (encapsulation header included).
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, Ros2Error> {
        let mut r = CdrReader::new(bytes)?;
        let msg = Self {
            header: Header::read(&mut r)?,
            name: r.strings()?,
            position: r.f64s()?,
            velocity: r.f64s()?,
            effort: r.f64s()?,
        };
        r.finish()?;
        Ok(msg)
    }
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`: the joints' state at `time_from_start`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectoryPoint {
    /// Positions, rad or m.
    pub positions: Vec<f64>,
    /// Velocities, rad/s or m/s.
    pub velocities: Vec<f64>,
    /// Accelerations, rad/s² or m/s².
    pub accelerations: Vec<f64>,
    /// Efforts, N·m or N.
    pub effort: Vec<f64>,
    /// When, after the trajectory's start (`header.stamp`, or now if zero), this point is to be reached.
    pub time_from_start: Duration,
}

impl JointTrajectoryPoint {
    fn write(&self, w: &mut CdrWriter) -> Result<(), Ros2Error> {
        w.f64s(&self.positions)?;
        w.f64s(&self.velocities)?;
        w.f64s(&self.accelerations)?;
        w.f64s(&self.effort)?;
        self.time_from_start.write(w)
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, Ros2Error> {
        Ok(Self {
            positions: r.f64s()?,
            velocities: r.f64s()?,
            accelerations: r.f64s()?,
            effort: r.f64s()?,
            time_from_start: Duration::read(r)?,
        })
    }
}

/// `trajectory_msgs/msg/JointTrajectory`: named joints and the points they pass through.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectory {
    /// The header; a zero `stamp` means "start now" for ros2_control's joint_trajectory_controller.
    pub header: Header,
    /// Joint names, in the order of every point's arrays.
    pub joint_names: Vec<String>,
    /// The points, in increasing `time_from_start`.
    pub points: Vec<JointTrajectoryPoint>,
}

impl JointTrajectory {
    /// A trajectory of one point reached `time_from_start` after now: the natural message for a stream of
    /// joint commands. Empty `velocities`/`accelerations` are allowed.
    pub fn single_point(
        joint_names: Vec<String>,
        positions: Vec<f64>,
        velocities: Vec<f64>,
        accelerations: Vec<f64>,
        time_from_start: Duration,
    ) -> Self {
        Self {
            header: Header::default(),
            joint_names,
            points: vec![JointTrajectoryPoint {
                positions,
                velocities,
                accelerations,
                effort: vec![],
                time_from_start,
            }],
        }
    }

    /// Checks the message: every point's positions as long as the names, the other arrays empty or as long,
    /// every value finite, times increasing.
    pub fn validate(&self) -> Result<(), Ros2Error> {
        let n = self.joint_names.len();
        let mut last = None;
        for p in &self.points {
            check_values("positions", &p.positions, n, false)?;
            check_values("velocities", &p.velocities, n, true)?;
            check_values("accelerations", &p.accelerations, n, true)?;
            check_values("effort", &p.effort, n, true)?;
            let t = (p.time_from_start.sec, p.time_from_start.nanosec);
            if last.is_some_and(|last| t <= last) {
                return Err(Ros2Error::TimeNotIncreasing { seconds: p.time_from_start.as_secs_f64() });
            }
            last = Some(t);
        }
        Ok(())
    }

    /// The CDR bytes of the message, encapsulation header included; fails on an invalid message.
    pub fn to_cdr(&self) -> Result<Vec<u8>, Ros2Error> {
        self.validate()?;
        let mut w = CdrWriter::new();
        self.header.write(&mut w)?;
        w.strings(&self.joint_names)?;
        w.len(self.points.len())?;
        self.points.iter().try_for_each(|p| p.write(&mut w))?;
        Ok(w.finish())
    }

    /// Decodes a message from CDR bytes (encapsulation header included).
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, Ros2Error> {
        let mut r = CdrReader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let joint_names = r.strings()?;
        // A point takes at least four empty arrays and a duration: 24 bytes.
        let n = r.len(24)?;
        let points = (0..n).map(|_| JointTrajectoryPoint::read(&mut r)).collect::<Result<_, _>>()?;
        r.finish()?;
        Ok(Self { header, joint_names, points })
    }
}

/// `std_msgs/msg/Float64MultiArray`: what ros2_control's forward_command_controller takes, one value per joint in
/// the controller's joint order. teleglove writes an empty layout (a plain vector), as `ros2 topic pub` does.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Float64MultiArray {
    /// `layout.dim`: (label, size, stride) per dimension.
    pub dims: Vec<(String, u32, u32)>,
    /// `layout.data_offset`.
    pub data_offset: u32,
    /// The values, rad or m.
    pub data: Vec<f64>,
}

impl Float64MultiArray {
    /// The CDR bytes of the message, encapsulation header included; fails on a non-finite value.
    pub fn to_cdr(&self) -> Result<Vec<u8>, Ros2Error> {
        check_values("data", &self.data, self.data.len(), false)?;
        let mut w = CdrWriter::new();
        w.len(self.dims.len())?;
        for (label, size, stride) in &self.dims {
            w.string(label)?;
            w.u32(*size);
            w.u32(*stride);
        }
        w.u32(self.data_offset);
        w.f64s(&self.data)?;
        Ok(w.finish())
    }

    /// Decodes a message from CDR bytes (encapsulation header included).
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, Ros2Error> {
        let mut r = CdrReader::new(bytes)?;
        // A dimension takes at least an empty string (4 + 1 bytes) and two u32: 13 bytes.
        let n = r.len(13)?;
        let dims = (0..n).map(|_| Ok((r.string()?, r.u32()?, r.u32()?))).collect::<Result<_, Ros2Error>>()?;
        let data_offset = r.u32()?;
        let data = r.f64s()?;
        r.finish()?;
        Ok(Self { dims, data_offset, data })
    }
}

/// The CDR bytes of a `sensor_msgs/msg/JointState` joint command: names, positions (rad), velocities (rad/s,
/// empty or one per joint), stamped `stamp`, no effort. Fails on mismatched lengths or a non-finite value, so
/// that no NaN leaves the bridge.
pub fn encode_joint_state(
    names: &[String],
    position: &[f64],
    velocity: &[f64],
    stamp: Time,
) -> Result<Vec<u8>, Ros2Error> {
    check_values("position", position, names.len(), false)?;
    JointState {
        header: Header { stamp, frame_id: String::new() },
        name: names.to_vec(),
        position: position.to_vec(),
        velocity: velocity.to_vec(),
        effort: vec![],
    }
    .to_cdr()
}

/// The CDR bytes of a one-point `trajectory_msgs/msg/JointTrajectory` joint command: reach `position` (rad) with
/// `velocity` (rad/s) and `acceleration` (rad/s²), each empty or one per joint, `time_from_start` after now.
pub fn encode_joint_trajectory(
    names: &[String],
    position: &[f64],
    velocity: &[f64],
    acceleration: &[f64],
    time_from_start: Duration,
) -> Result<Vec<u8>, Ros2Error> {
    JointTrajectory::single_point(
        names.to_vec(),
        position.to_vec(),
        velocity.to_vec(),
        acceleration.to_vec(),
        time_from_start,
    )
    .to_cdr()
}
