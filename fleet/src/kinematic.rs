//! Kinematic robots: what `mcaa fleet-sim` moves in wall time in place of real bases, so the
//! fleet runtime has something to drive in tests and benchmarks. A unicycle integrates its
//! forward speed along its heading and its turn rate into the heading; a holonomic base its
//! body-frame velocity. Commands are taken as given (the fleet's controller keeps the limits);
//! a robot holds its last command until a new one comes, as a base driver does.

use crate::control::{Pose2, Twist2};
use crate::file::Base;
use crate::frames::wrap_angle;

/// One simulated base.
#[derive(Clone, Debug)]
pub struct KinematicRobot {
    pub base: Base,
    pub pose: Pose2,
    /// The command being executed.
    pub command: Twist2,
}

impl KinematicRobot {
    pub fn new(base: Base, pose: Pose2) -> KinematicRobot {
        KinematicRobot {
            base,
            pose,
            command: Twist2::ZERO,
        }
    }

    /// `dt` seconds under the current command (exact arcs for a unicycle).
    pub fn advance(&mut self, dt: f64) {
        let c = self.command;
        match self.base {
            Base::Holonomic => {
                let v = self.pose.to_fixed(c.linear);
                self.pose.x += v[0] * dt;
                self.pose.y += v[1] * dt;
                self.pose.yaw = wrap_angle(self.pose.yaw + c.angular * dt);
            }
            Base::Unicycle => {
                let (v, w) = (c.linear[0], c.angular);
                let yaw = self.pose.yaw;
                if w.abs() < 1e-9 {
                    self.pose.x += v * yaw.cos() * dt;
                    self.pose.y += v * yaw.sin() * dt;
                } else {
                    let yaw2 = yaw + w * dt;
                    self.pose.x += v / w * (yaw2.sin() - yaw.sin());
                    self.pose.y -= v / w * (yaw2.cos() - yaw.cos());
                }
                self.pose.yaw = wrap_angle(yaw + w * dt);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_unicycle_driven_on_a_circle_comes_back_to_its_start() {
        // 1 m/s at 1 rad/s: a circle of radius 1 in 2 pi seconds.
        let mut r = KinematicRobot::new(Base::Unicycle, Pose2::default());
        r.command = Twist2 {
            linear: [1.0, 0.0],
            angular: 1.0,
        };
        r.advance(std::f64::consts::FRAC_PI_2);
        assert!(
            (r.pose.x - 1.0).abs() < 1e-12 && (r.pose.y - 1.0).abs() < 1e-12,
            "{:?}",
            r.pose
        );
        for _ in 0..1000 {
            r.advance(std::f64::consts::TAU * 0.75 / 1000.0);
        }
        assert!(
            r.pose.x.abs() < 1e-9 && r.pose.y.abs() < 1e-9,
            "{:?}",
            r.pose
        );
    }

    #[test]
    fn a_holonomic_base_moves_in_its_own_frame() {
        let mut r = KinematicRobot::new(
            Base::Holonomic,
            Pose2 {
                x: 1.0,
                y: 0.0,
                yaw: std::f64::consts::FRAC_PI_2,
            },
        );
        r.command = Twist2 {
            linear: [0.0, 0.5],
            angular: 0.0,
        };
        r.advance(2.0);
        // Its left is map's -x.
        assert!(
            (r.pose.x - 0.0).abs() < 1e-12 && r.pose.y.abs() < 1e-12,
            "{:?}",
            r.pose
        );
    }
}
