//! [`Robot::to_urdf`]: the model as URDF text that the reader (and
//! urdfdom, so Pinocchio) reads back.

use std::fmt::Write as _;

use nalgebra::{Rotation3, Vector3};

use super::transmission::ZFD_NAMESPACE;
use crate::drive::DriveSource;
use crate::model::{JointType, MotorSpec, RawJoint, Robot};

/// Drake's namespace, declared on `<robot>` for `drake:rotor_inertia`.
pub const DRAKE_NAMESPACE: &str = "http://drake.mit.edu";

pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A limit as URDF writes it: an infinite one is `0` (none).
fn lim(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "0".into()
    }
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn write_link(s: &mut String, r: &RawJoint) {
    let i = &r.inertial;
    let e = i.inertia_entries();
    let _ = writeln!(s, "  <link name=\"{}\">", xml_escape(&r.child_link));
    if i.mass > 0.0 {
        let _ = writeln!(s, "    <inertial>");
        let _ = writeln!(s, "      <origin xyz=\"{}\" rpy=\"0 0 0\"/>", v3(&i.com));
        let _ = writeln!(s, "      <mass value=\"{}\"/>", i.mass);
        let _ = writeln!(
            s,
            "      <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>",
            e[0], e[3], e[4], e[1], e[5], e[2]
        );
        let _ = writeln!(s, "    </inertial>");
    }
    let _ = writeln!(s, "  </link>");
}

fn write_joint(s: &mut String, r: &RawJoint) {
    let kind = match r.kind {
        None => "fixed",
        Some(JointType::Prismatic) => "prismatic",
        Some(JointType::Revolute) if r.limits.lower.is_finite() => "revolute",
        Some(JointType::Revolute) => "continuous",
    };
    // the rpy the model was read with, so that export -> import is exact
    let [roll, pitch, yaw] = r.origin_rpy.unwrap_or_else(|| {
        let (a, b, c) = Rotation3::from_matrix_unchecked(r.rot).euler_angles();
        [a, b, c]
    });
    let _ = writeln!(
        s,
        "  <joint name=\"{}\" type=\"{}\">",
        xml_escape(&r.name),
        kind
    );
    let _ = writeln!(s, "    <parent link=\"{}\"/>", xml_escape(&r.parent_link));
    let _ = writeln!(s, "    <child link=\"{}\"/>", xml_escape(&r.child_link));
    let _ = writeln!(
        s,
        "    <origin xyz=\"{}\" rpy=\"{roll} {pitch} {yaw}\"/>",
        v3(&r.pos)
    );
    if r.kind.is_some() {
        let _ = writeln!(s, "    <axis xyz=\"{}\"/>", v3(&r.axis));
        let l = &r.limits;
        let _ = writeln!(
            s,
            "    <limit lower=\"{}\" upper=\"{}\" velocity=\"{}\" effort=\"{}\"/>",
            lim(l.lower),
            lim(l.upper),
            lim(l.velocity),
            lim(l.effort)
        );
        let _ = writeln!(
            s,
            "    <dynamics damping=\"{}\" friction=\"{}\"/>",
            r.friction.viscous, r.friction.coulomb_positive
        );
    }
    let _ = writeln!(s, "  </joint>");
}

/// A ROS simple transmission with the gear ratio as `<mechanicalReduction>`
/// and the rotor inertia as Drake's `drake:rotor_inertia` (and
/// `drake:gear_ratio`, for Drake, which reads only that).
fn write_transmission(s: &mut String, r: &RawJoint, motor: Option<&MotorSpec>) {
    let name = xml_escape(&r.name);
    let d = &r.drive;
    let iface = "hardware_interface/EffortJointInterface";
    let _ = writeln!(s, "  <transmission name=\"{name}_transmission\">");
    let _ = writeln!(
        s,
        "    <type>transmission_interface/SimpleTransmission</type>"
    );
    let _ = writeln!(s, "    <joint name=\"{name}\">");
    let _ = writeln!(s, "      <hardwareInterface>{iface}</hardwareInterface>");
    let _ = writeln!(s, "    </joint>");
    let _ = writeln!(s, "    <actuator name=\"{name}_motor\">");
    let _ = writeln!(s, "      <hardwareInterface>{iface}</hardwareInterface>");
    let _ = writeln!(
        s,
        "      <mechanicalReduction>{}</mechanicalReduction>",
        d.gear_ratio
    );
    let _ = writeln!(s, "      <drake:gear_ratio value=\"{}\"/>", d.gear_ratio);
    let _ = writeln!(
        s,
        "      <drake:rotor_inertia value=\"{}\"/>",
        d.rotor_inertia
    );
    if let (Some(name), Some(m)) = (&d.motor, motor) {
        let damping = m
            .viscous_damping
            .map_or(String::new(), |b| format!(" viscous_damping=\"{b}\""));
        let _ = writeln!(
            s,
            "      <zfd:motor name=\"{}\" pole_pairs=\"{}\" rs=\"{}\" ld=\"{}\" lq=\"{}\" flux_linkage=\"{}\" rated_current=\"{}\" max_current=\"{}\" dc_bus_voltage=\"{}\"{damping}/>",
            xml_escape(name),
            m.pole_pairs,
            m.rs,
            m.ld,
            m.lq,
            m.flux_linkage,
            m.rated_current,
            m.max_current,
            m.dc_bus_voltage
        );
    }
    let _ = writeln!(s, "    </actuator>");
    let _ = writeln!(s, "  </transmission>");
}

impl Robot {
    /// The model as URDF text: one link per body and per fixed-joint link
    /// (inertials about their COM, rpy 0), each joint with the `rpy` it was
    /// read with (a URDF model exports to the same numbers), limits,
    /// `<dynamics>` carrying viscous (damping) and Coulomb (friction,
    /// positive direction) friction, and for each moving joint whose drive
    /// is not the placeholder a ROS `<transmission>` with
    /// `<mechanicalReduction>` and Drake's `drake:rotor_inertia` (the
    /// namespace `xmlns:drake` is declared, so urdfdom, Pinocchio and Drake
    /// read it). The motors, which no URDF convention has, go into zfd's own
    /// namespace (`<zfd:motor>` in the actuator, `<zfd:drives>` for the
    /// encoder resolution and control rate; [`ZFD_NAMESPACE`]), which other
    /// tools ignore. Not written: the negative-direction Coulomb level and
    /// Stribeck friction.
    pub fn to_urdf(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            s,
            "<!-- written by zfd from model {} -->",
            xml_escape(&self.name).replace("--", "- -")
        );
        let _ = writeln!(
            s,
            "<robot name=\"{}\" xmlns:drake=\"{DRAKE_NAMESPACE}\" xmlns:zfd=\"{ZFD_NAMESPACE}\">",
            xml_escape(&self.name)
        );
        if self.encoder_counts_per_rev.is_some() || self.control_rate_hz.is_some() {
            let mut attrs = String::new();
            if let Some(c) = self.encoder_counts_per_rev {
                let _ = write!(attrs, " encoder_counts_per_rev=\"{c}\"");
            }
            if let Some(r) = self.control_rate_hz {
                let _ = write!(attrs, " control_rate_hz=\"{r}\"");
            }
            let _ = writeln!(s, "  <zfd:drives{attrs}/>");
        }
        let _ = writeln!(s, "  <link name=\"{}\"/>", xml_escape(&self.base_link));
        for r in &self.raw {
            write_link(&mut s, r);
            write_joint(&mut s, r);
        }
        for r in &self.raw {
            if r.kind.is_some() && r.drive_source != DriveSource::Placeholder {
                let motor = r.drive.motor.as_ref().and_then(|m| self.motors.get(m));
                write_transmission(&mut s, r, motor);
            }
        }
        let _ = writeln!(s, "</robot>");
        s
    }
}
