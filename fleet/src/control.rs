//! The waypoint controller: a robot's pose and its current goal (where the policy's move puts
//! it) in, a velocity command out, at the control rate, within the base's velocity and
//! acceleration limits.
//!
//! A goal is reached by proportional control, fast enough that a move is done well within one
//! policy step: the speed asked is `gain * distance` (gain `4 / step_period`, so the distance
//! left after one step is about e^-4 = 2 % of the move) capped at the speed limit. A unicycle
//! turns towards the goal (or away from it, to reverse: a differential drive backs up as well as
//! it drives on), slowing while it is turned away; a holonomic base moves straight at it and
//! keeps its heading. Within `tolerance` of the goal a robot stops, so it does not circle the
//! point.

use crate::file::{Base, Limits};
use crate::frames::wrap_angle;

/// A planar pose in the arena's frame: metres and radians (counter-clockwise from x).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub fn position(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// A body-frame velocity in the fixed frame.
    pub fn to_fixed(&self, body: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [c * body[0] - s * body[1], s * body[0] + c * body[1]]
    }

    /// A fixed-frame velocity in the body frame.
    pub fn to_body(&self, fixed: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [c * fixed[0] + s * fixed[1], -s * fixed[0] + c * fixed[1]]
    }
}

/// A velocity command in the robot's body frame (REP 103: x forward, y left), as
/// `geometry_msgs/Twist` carries it: m/s and rad/s. A unicycle's `linear[1]` is always 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist2 {
    pub linear: [f64; 2],
    pub angular: f64,
}

impl Twist2 {
    pub const ZERO: Twist2 = Twist2 {
        linear: [0.0, 0.0],
        angular: 0.0,
    };

    pub fn speed(&self) -> f64 {
        self.linear[0].hypot(self.linear[1])
    }
}

/// One robot's waypoint tracker. It remembers the last command, for the acceleration limits.
#[derive(Clone, Debug)]
pub struct WaypointController {
    base: Base,
    limits: Limits,
    /// 1/s: speed asked per metre left.
    gain: f64,
    /// Metres from the goal within which the robot stops.
    pub tolerance: f64,
    last: Twist2,
}

impl WaypointController {
    /// A controller for a base with these limits, reaching a goal well within `step_period`.
    pub fn new(base: Base, limits: Limits, step_period: f64) -> WaypointController {
        WaypointController {
            base,
            limits,
            gain: 4.0 / step_period.max(1e-3),
            tolerance: 0.005,
            last: Twist2::ZERO,
        }
    }

    /// The command that takes a robot at `pose` towards `goal` (metres, the fixed frame), `dt`
    /// seconds after the last command.
    pub fn command(&mut self, pose: Pose2, goal: [f64; 2], dt: f64) -> Twist2 {
        let (dx, dy) = (goal[0] - pose.x, goal[1] - pose.y);
        let d = dx.hypot(dy);
        let want = if d < self.tolerance || !d.is_finite() {
            Twist2::ZERO
        } else {
            let speed = (self.gain * d).min(self.limits.linear);
            match self.base {
                Base::Holonomic => Twist2 {
                    linear: pose.to_body([speed * dx / d, speed * dy / d]),
                    angular: 0.0,
                },
                Base::Unicycle => {
                    let bearing = wrap_angle(dy.atan2(dx) - pose.yaw);
                    // Backing up is as good as driving on: face the goal with whichever end is
                    // nearer to it.
                    let (alpha, sign) = if bearing.abs() > std::f64::consts::FRAC_PI_2 {
                        (wrap_angle(bearing - std::f64::consts::PI), -1.0)
                    } else {
                        (bearing, 1.0)
                    };
                    let turn =
                        (2.0 * self.gain * alpha).clamp(-self.limits.angular, self.limits.angular);
                    Twist2 {
                        linear: [sign * speed * alpha.cos().max(0.0), 0.0],
                        angular: turn,
                    }
                }
            }
        };
        self.limit(want, dt)
    }

    /// The velocity (the fixed frame) a point robot at `pose` would take towards `goal` under
    /// the same speed rule as [`command`](Self::command): what the robot means to do, which
    /// the safety filter slides along its margins. A unicycle's command is only its heading's
    /// share of it, so a margin met head on would otherwise hide where the robot wants to go.
    pub fn intent(&self, pose: Pose2, goal: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (goal[0] - pose.x, goal[1] - pose.y);
        let d = dx.hypot(dy);
        if d < self.tolerance || !d.is_finite() {
            return [0.0, 0.0];
        }
        let speed = (self.gain * d).min(self.limits.linear);
        [speed * dx / d, speed * dy / d]
    }

    /// The goal that [`command`](Self::command) drives towards at planar velocity `v` (the
    /// fixed frame) from `pose`: `v` over the gain ahead, as long as `v` is within the limit.
    pub fn goal_at_velocity(&self, pose: Pose2, v: [f64; 2]) -> [f64; 2] {
        [pose.x + v[0] / self.gain, pose.y + v[1] / self.gain]
    }

    pub fn base(&self) -> Base {
        self.base
    }

    /// A stop that skips the acceleration limits: what the watchdog and the emergency stop
    /// send. The next command ramps up from rest.
    pub fn halt(&mut self) -> Twist2 {
        self.last = Twist2::ZERO;
        Twist2::ZERO
    }

    /// The last command sent.
    pub fn last(&self) -> Twist2 {
        self.last
    }

    /// The last command, as the safety filter left it (the acceleration limits count from it).
    pub fn set_last(&mut self, sent: Twist2) {
        self.last = sent;
    }

    /// `want`, changed from the last command by no more than the accelerations allow in `dt`.
    fn limit(&mut self, want: Twist2, dt: f64) -> Twist2 {
        let dt = dt.max(0.0);
        let dv = [
            want.linear[0] - self.last.linear[0],
            want.linear[1] - self.last.linear[1],
        ];
        let step = self.limits.linear_accel * dt;
        let n = dv[0].hypot(dv[1]);
        let k = if n > step { step / n } else { 1.0 };
        let dw = (want.angular - self.last.angular).clamp(
            -self.limits.angular_accel * dt,
            self.limits.angular_accel * dt,
        );
        let out = Twist2 {
            linear: [
                self.last.linear[0] + k * dv[0],
                self.last.linear[1] + k * dv[1],
            ],
            angular: if self.base == Base::Holonomic {
                0.0
            } else {
                self.last.angular + dw
            },
        };
        self.last = out;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits {
            linear: 0.5,
            angular: 2.0,
            linear_accel: 1.0,
            angular_accel: 4.0,
        }
    }

    #[test]
    fn a_unicycle_facing_its_goal_drives_straight_at_it_within_the_limits() {
        let mut c = WaypointController::new(Base::Unicycle, limits(), 1.0);
        let pose = Pose2 {
            x: 1.0,
            y: 1.0,
            yaw: 0.0,
        };
        // 2 m ahead: gain 4 asks 8 m/s, capped at 0.5; from rest, 1 m/s^2 over 0.05 s is 0.05.
        let t = c.command(pose, [3.0, 1.0], 0.05);
        assert!((t.linear[0] - 0.05).abs() < 1e-12, "{t:?}");
        assert_eq!((t.linear[1], t.angular), (0.0, 0.0));
        for _ in 0..20 {
            c.command(pose, [3.0, 1.0], 0.05);
        }
        assert!((c.command(pose, [3.0, 1.0], 0.05).linear[0] - 0.5).abs() < 1e-12);
        // 0.1 m ahead: 0.4 m/s asked, below the cap, reached after two periods of braking.
        let t = c.command(pose, [1.1, 1.0], 0.05);
        assert!((t.linear[0] - 0.45).abs() < 1e-9, "{t:?}");
        let t = c.command(pose, [1.1, 1.0], 0.05);
        assert!((t.linear[0] - 0.4).abs() < 1e-9, "{t:?}");
    }

    #[test]
    fn a_unicycle_backs_up_to_a_goal_behind_it_and_turns_to_one_beside_it() {
        let mut c = WaypointController::new(Base::Unicycle, limits(), 1.0);
        c.limits.linear_accel = 1e9;
        c.limits.angular_accel = 1e9;
        let pose = Pose2::default();
        let t = c.command(pose, [-1.0, 0.0], 0.05);
        assert!(
            (t.linear[0] + 0.5).abs() < 1e-12 && t.angular.abs() < 1e-12,
            "{t:?}"
        );
        // Straight to the left: turn at the limit, no speed (cos 90 degrees).
        let t = c.command(pose, [0.0, 1.0], 0.05);
        assert!(
            t.linear[0].abs() < 1e-9 && (t.angular - 2.0).abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn a_holonomic_base_moves_straight_at_its_goal_in_its_own_frame() {
        let mut c = WaypointController::new(Base::Holonomic, limits(), 1.0);
        c.limits.linear_accel = 1e9;
        // Facing +y, its left is map's -x: the goal 1 m along -x is straight to its left.
        let pose = Pose2 {
            x: 0.0,
            y: 0.0,
            yaw: std::f64::consts::FRAC_PI_2,
        };
        let t = c.command(pose, [-1.0, 0.0], 0.05);
        assert!(
            t.linear[0].abs() < 1e-12 && (t.linear[1] - 0.5).abs() < 1e-12,
            "{t:?}"
        );
        assert_eq!(t.angular, 0.0);
    }

    #[test]
    fn at_the_goal_it_stops_and_a_halt_skips_the_ramp() {
        let mut c = WaypointController::new(Base::Unicycle, limits(), 1.0);
        c.set_last(Twist2 {
            linear: [0.5, 0.0],
            angular: 0.0,
        });
        // At the goal: slowing down is limited too, 0.05 a period.
        let t = c.command(Pose2::default(), [0.001, 0.0], 0.05);
        assert!((t.linear[0] - 0.45).abs() < 1e-12, "{t:?}");
        assert_eq!(c.halt(), Twist2::ZERO);
        let t = c.command(Pose2::default(), [5.0, 0.0], 0.05);
        assert!((t.linear[0] - 0.05).abs() < 1e-12, "{t:?}");
    }

    #[test]
    fn body_and_fixed_frames_are_inverse() {
        let p = Pose2 {
            x: 0.0,
            y: 0.0,
            yaw: 0.7,
        };
        let v = p.to_body(p.to_fixed([0.3, -0.2]));
        assert!((v[0] - 0.3).abs() < 1e-12 && (v[1] + 0.2).abs() < 1e-12);
    }
}
