//! The safety filter every command passes before it is sent: a geofence and a minimum
//! separation between robots, kept by barrier certificates as the Robotarium keeps them.
//!
//! Each margin is a function h of the positions that is positive when safe: `d^2 - D^2` for a
//! pair at distance d (D the separation kept), the distance to each wall of the fence. A command
//! is let through when it keeps `dh/dt >= -gamma * h`: far from a margin anything goes, near it
//! only slowing down, on it only moving away, so h never crosses 0 in continuous time. A pair
//! shares its constraint, each robot taking half (the filter runs over the whole fleet at once);
//! a robot the fleet does not drive (stopped: lost, halted) is a fixed obstacle, and the driven
//! one takes it all.
//!
//! Commands come out of the filter as close to what was asked as the constraints allow. A
//! holonomic base's planar velocity is projected onto them in turn (it slides along a margin); a
//! unicycle, which cannot move sideways, keeps as much of its speed along its heading as the
//! margins allow and steers towards where they would slide a point robot. A robot held back by
//! another keeps right first ([`KEEP_RIGHT`]): two robots head on both swerve and pass, where
//! exact projection would leave them facing each other for good. A unicycle that meets a
//! margin on the way to its goal is sent along the margin instead ([`SafetyFilter::detours`]):
//! what it means to do, a point robot's velocity to its goal, is slid along the margins, and its
//! controller drives that slide; otherwise the controller turns it back to its goal as fast as
//! the filter turns it away, and two robots whose goals lie across each other stand at the margin
//! for good (on `loose` at 0.3 m apart, a quarter of the rovers' policy steps ended there). The
//! separation kept is
//! `min_separation` times [`SEPARATION_MARGIN`], so that the sampled control does not eat into
//! the distance promised. (Filtering a point ahead of a unicycle, as the Robotarium does, was
//! tried and measured worse here: it locked crowded start squares more often.)

use crate::control::{Pose2, Twist2};
use crate::file::{Base, Safety};
use crate::frames::wrap_angle;

/// The separation the filter keeps, over the one a fleet file asks for.
pub const SEPARATION_MARGIN: f64 = 1.25;

/// The barrier's rate, 1/s: how fast a robot may close on a margin, per unit of margin left.
/// A control period at 10 to 20 Hz closes at most a half to a quarter of what is left, so the
/// sampled control keeps the margin; a slower rate slows robots that merely pass near each
/// other: at 2, two robots a metre apart 0.3 m kept may close at 0.43 m/s each. `greedy` on
/// `loose`'s 20 robots 0.3 m apart, in virtual time, made 0.86 of the simulator's team fitness
/// at 2, 0.95 at 4, 0.96 at 5, 0.97 at 6 and 8 (ten seeds each, no violation).
pub const BARRIER_GAIN: f64 = 5.0;

/// rad/s per radian: how hard a unicycle steers towards the direction a margin slides it.
const STEER_GAIN: f64 = 4.0;

/// One robot as the filter sees it.
#[derive(Clone, Copy, Debug)]
pub struct Body {
    /// Its last known pose (the fixed frame, metres).
    pub pose: Pose2,
    pub base: Base,
    /// Whether the fleet drives it now; one that is not stands still, an obstacle.
    pub driven: bool,
    /// A drone in flight: it keeps its separation from the other flying robots, and passes over
    /// the ground ones.
    pub airborne: bool,
    /// rad/s: the turn rate the filter may ask of a unicycle to steer it round a margin.
    pub turn_limit: f64,
    /// m/s: the fastest the filter may send it (a margin can ask a holonomic base to back away
    /// faster than it can go: it goes as fast as it can).
    pub speed_limit: f64,
    /// Metres its pose may be off: the filter keeps that much more from every other robot and
    /// every wall.
    pub uncertainty: f64,
}

/// The geofence and the separation, as barrier constraints on the commands.
#[derive(Clone, Debug)]
pub struct SafetyFilter {
    geofence: Option<[[f64; 2]; 2]>,
    separation: f64,
}

/// `a . v >= b` on a robot's planar velocity (the fixed frame).
#[derive(Clone, Copy, Debug)]
struct Constraint {
    a: [f64; 2],
    b: f64,
    /// A separation from another robot (not a wall).
    pair: bool,
}

impl SafetyFilter {
    /// The fence and separation of `safety`; each robot's pose uncertainty comes with its
    /// [`Body`].
    pub fn new(safety: &Safety) -> SafetyFilter {
        SafetyFilter {
            geofence: safety.geofence,
            separation: safety.min_separation * SEPARATION_MARGIN,
        }
    }

    /// Filters `commands` (one per robot, body frames) in place; a robot not driven gets zero.
    pub fn filter(&self, bodies: &[Body], commands: &mut [Twist2]) {
        assert_eq!(bodies.len(), commands.len());
        let mut constraints = Vec::new();
        for i in 0..bodies.len() {
            if !bodies[i].driven {
                commands[i] = Twist2::ZERO;
                continue;
            }
            constraints.clear();
            self.constraints_of(i, bodies, &mut constraints);
            let me = &bodies[i];
            commands[i] = match me.base {
                Base::Holonomic => {
                    let v = me.pose.to_fixed(commands[i].linear);
                    let v = project(keep_right(v, &constraints), &constraints);
                    let speed = v[0].hypot(v[1]);
                    let v = if speed > me.speed_limit {
                        let k = me.speed_limit / speed;
                        [k * v[0], k * v[1]]
                    } else {
                        v
                    };
                    Twist2 {
                        linear: me.pose.to_body(v),
                        angular: commands[i].angular,
                    }
                }
                Base::Unicycle => {
                    let c = commands[i];
                    let u = me.pose.to_fixed([c.linear[0], 0.0]);
                    let slide = project(keep_right(u, &constraints), &constraints);
                    let (dx, dy) = (slide[0] - u[0], slide[1] - u[1]);
                    // Where the margins would slide a point robot, a unicycle steers: it turns
                    // (on top of the turn asked) towards the slide (or away from it, backing up) and goes on at the speed
                    // along its heading that keeps every margin.
                    let angular = if dx.hypot(dy) > 1e-9 && slide[0].hypot(slide[1]) > 1e-9 {
                        let mut bearing = wrap_angle(slide[1].atan2(slide[0]) - me.pose.yaw);
                        if c.linear[0] < 0.0 {
                            bearing = wrap_angle(bearing - std::f64::consts::PI);
                        }
                        (c.angular + STEER_GAIN * bearing).clamp(-me.turn_limit, me.turn_limit)
                    } else {
                        c.angular
                    };
                    let k = largest_scale(u, &constraints);
                    Twist2 {
                        linear: [k * c.linear[0], 0.0],
                        angular,
                    }
                }
            };
        }
    }

    /// Where each driven unicycle that meets a margin head on should head instead: the
    /// velocity it means to take (`intents`, the fixed frame, one per robot) slid along the
    /// margins as a holonomic base's is, for a robot that [`filter`](Self::filter) would
    /// otherwise hold still; `None` for every other robot. A unicycle's command is only its
    /// heading's share of where it means to go: facing another robot across its goal, the
    /// controller turns it back at the margin as fast as the filter turns it away, and the two
    /// stand facing each other for good. Steered along the slide instead, it goes round.
    pub fn detours(&self, bodies: &[Body], intents: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
        assert_eq!(bodies.len(), intents.len());
        let mut constraints = Vec::new();
        (0..bodies.len())
            .map(|i| {
                let me = &bodies[i];
                if !me.driven || me.base != Base::Unicycle {
                    return None;
                }
                constraints.clear();
                self.constraints_of(i, bodies, &mut constraints);
                let w = intents[i];
                let blocked = constraints
                    .iter()
                    .any(|c| c.pair && c.a[0] * w[0] + c.a[1] * w[1] < c.b);
                blocked.then(|| project(keep_right(w, &constraints), &constraints))
            })
            .collect()
    }

    fn constraints_of(&self, i: usize, bodies: &[Body], out: &mut Vec<Constraint>) {
        let p = bodies[i].pose.position();
        let g = BARRIER_GAIN;
        // A pose off by up to u: a robot may be u nearer a wall than measured, and two robots
        // each their own u nearer each other.
        let u = bodies[i].uncertainty;
        if let Some([lo, hi]) = self
            .geofence
            .map(|[lo, hi]| [[lo[0] + u, lo[1] + u], [hi[0] - u, hi[1] - u]])
        {
            // h = x - x_min: dh/dt = v_x >= -g h; and so on for each wall.
            out.push(Constraint {
                a: [1.0, 0.0],
                b: -g * (p[0] - lo[0]),
                pair: false,
            });
            out.push(Constraint {
                a: [-1.0, 0.0],
                b: -g * (hi[0] - p[0]),
                pair: false,
            });
            out.push(Constraint {
                a: [0.0, 1.0],
                b: -g * (p[1] - lo[1]),
                pair: false,
            });
            out.push(Constraint {
                a: [0.0, -1.0],
                b: -g * (hi[1] - p[1]),
                pair: false,
            });
        }
        for (j, other) in bodies.iter().enumerate() {
            // A drone in flight passes over robots on the ground.
            if j == i || other.airborne != bodies[i].airborne {
                continue;
            }
            let kept = self.separation + u + other.uncertainty;
            let d2_min = kept * kept;
            let q = other.pose.position();
            let n = [p[0] - q[0], p[1] - q[1]];
            let h = n[0] * n[0] + n[1] * n[1] - d2_min;
            // Pairs far apart cannot meet within a control period; skip them.
            if h > 16.0 * d2_min {
                continue;
            }
            // dh/dt = 2 n . (v_i - v_j) >= -g h; a driven pair splits it, 2 n . v_i >= -g h / 2.
            let share = if other.driven { 0.5 } else { 1.0 };
            out.push(Constraint {
                a: [2.0 * n[0], 2.0 * n[1]],
                b: -g * h * share,
                pair: true,
            });
        }
    }

    /// The smallest distance between two of the positions, and the pair (`None` for fewer than
    /// two): what a run logs to show the separation held.
    pub fn closest_pair(positions: &[[f64; 2]]) -> Option<(f64, usize, usize)> {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                let d =
                    (positions[i][0] - positions[j][0]).hypot(positions[i][1] - positions[j][1]);
                if best.is_none_or(|(b, _, _)| d < b) {
                    best = Some((d, i, j));
                }
            }
        }
        best
    }
}

/// Metres a second to the right, per metre a second asked, that a robot held back by another
/// adds before projection: two robots head on both keep right and pass, where exact projection
/// would leave them facing each other for good.
pub const KEEP_RIGHT: f64 = 0.5;

/// `v` with a push to its right when it closes on another robot faster than allowed.
fn keep_right(v: [f64; 2], constraints: &[Constraint]) -> [f64; 2] {
    let blocked = constraints
        .iter()
        .any(|c| c.pair && c.a[0] * v[0] + c.a[1] * v[1] < c.b);
    if blocked {
        [v[0] + KEEP_RIGHT * v[1], v[1] - KEEP_RIGHT * v[0]]
    } else {
        v
    }
}

/// `v` projected onto each violated constraint in turn, a few rounds (they are few and rarely
/// conflict); whatever still fails is then scaled away.
fn project(mut v: [f64; 2], constraints: &[Constraint]) -> [f64; 2] {
    for _ in 0..4 {
        let mut moved = false;
        for c in constraints {
            let av = c.a[0] * v[0] + c.a[1] * v[1];
            let aa = c.a[0] * c.a[0] + c.a[1] * c.a[1];
            if av < c.b && aa > 0.0 {
                let k = (c.b - av) / aa;
                v = [v[0] + k * c.a[0], v[1] + k * c.a[1]];
                moved = true;
            }
        }
        if !moved {
            return v;
        }
    }
    let k = largest_scale(v, constraints);
    [k * v[0], k * v[1]]
}

/// The largest k in [0, 1] for which `k * u` keeps every constraint that standing still keeps.
fn largest_scale(u: [f64; 2], constraints: &[Constraint]) -> f64 {
    let mut k: f64 = 1.0;
    for c in constraints {
        let au = c.a[0] * u[0] + c.a[1] * u[1];
        if au >= c.b {
            continue;
        }
        // au < b: moving along u closes on the margin faster than allowed at full speed.
        if c.b <= 0.0 {
            // Standing still is allowed (inside the margin): slow to the speed that is.
            k = k.min(c.b / au);
        } else if au < 0.0 {
            // Already past the margin and moving further in: stop.
            k = 0.0;
        }
        // Past the margin and moving out (0 <= au < b): keep going, as fast as asked.
    }
    k.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter(fence: Option<[[f64; 2]; 2]>) -> SafetyFilter {
        SafetyFilter::new(&Safety {
            geofence: fence,
            min_separation: 0.4,
            pose_timeout: 0.5,
            command_latency: 0.0,
            pose_uncertainty: 0.0,
        })
    }

    fn body(x: f64, y: f64, yaw: f64, base: Base) -> Body {
        Body {
            pose: Pose2 { x, y, yaw },
            base,
            driven: true,
            airborne: false,
            turn_limit: 2.0,
            speed_limit: 1.0,
            uncertainty: 0.0,
        }
    }

    #[test]
    fn two_robots_head_on_slow_by_hand_computed_amounts() {
        // Kept separation 0.5 (0.4 x 1.25). At distance 1: h = 1 - 0.25 = 0.75, each may close
        // at 2 n . v >= -5 * 0.75 / 2 with |n| = 1, so at 0.9375 m/s.
        let f = filter(None);
        let bodies = [
            body(0.0, 0.0, 0.0, Base::Unicycle),
            body(1.0, 0.0, std::f64::consts::PI, Base::Unicycle),
        ];
        let mut cmd = [
            Twist2 {
                linear: [1.0, 0.0],
                angular: 0.3,
            },
            Twist2 {
                linear: [0.2, 0.0],
                angular: 0.0,
            },
        ];
        f.filter(&bodies, &mut cmd);
        assert_eq!(BARRIER_GAIN, 5.0);
        assert!((cmd[0].linear[0] - 0.9375).abs() < 1e-12, "{cmd:?}");
        // Held back, it keeps right: the point-robot slide is (1, -0.5) projected, (0.9375,
        // -0.5), 28 degrees to its right, and it steers that way on top of the turn asked:
        // 0.3 + 4 atan2(-0.5, 0.9375) = -1.6598 rad/s.
        assert!(
            (cmd[0].angular - (0.3 + 4.0 * (-0.5f64).atan2(0.9375))).abs() < 1e-12,
            "it turns right: {cmd:?}"
        );
        assert!(
            (cmd[1].linear[0] - 0.2).abs() < 1e-12,
            "slow enough already"
        );
    }

    #[test]
    fn a_drone_in_flight_passes_over_a_rover_but_not_another_drone() {
        let f = filter(None);
        let mut drone = body(0.0, 0.0, 0.0, Base::Holonomic);
        drone.airborne = true;
        let rover = body(0.3, 0.0, 0.0, Base::Unicycle);
        let fast = Twist2 {
            linear: [1.0, 0.0],
            angular: 0.0,
        };
        let mut cmd = [fast, Twist2::ZERO];
        f.filter(&[drone, rover], &mut cmd);
        assert_eq!(cmd[0], fast, "over the rover at full speed");
        let mut other = rover;
        other.airborne = true;
        let mut cmd = [fast, Twist2::ZERO];
        f.filter(&[drone, other], &mut cmd);
        // 0.3 m from a drone, inside the kept 0.5 m: it may not close at all (the projection
        // backs it away).
        assert!(cmd[0].linear[0] <= 0.0, "{cmd:?}");
    }

    #[test]
    fn an_uncertain_pose_widens_every_margin_by_it() {
        // Off by up to 0.1 m: 0.4 x 1.25 + 2 x 0.1 = 0.7 kept, the fence 0.1 m in.
        let f = SafetyFilter::new(&Safety {
            geofence: Some([[0.0, 0.0], [5.0, 5.0]]),
            min_separation: 0.4,
            pose_timeout: 0.5,
            command_latency: 0.0,
            pose_uncertainty: 0.1,
        });
        let uncertain = |b: Body| Body {
            uncertainty: 0.1,
            ..b
        };
        let bodies = [
            uncertain(body(1.0, 1.0, 0.0, Base::Holonomic)),
            uncertain(body(2.0, 1.0, std::f64::consts::PI, Base::Holonomic)),
        ];
        let ahead = Twist2 {
            linear: [1.0, 0.0],
            angular: 0.0,
        };
        let mut cmd = [ahead, Twist2::ZERO];
        f.filter(&bodies, &mut cmd);
        // h = 1 - 0.49 = 0.51, a share of 2 v >= -5 h / 2: v <= 0.6375.
        assert!((cmd[0].linear[0] - 0.6375).abs() < 1e-12, "{cmd:?}");
        // 0.05 m from the wall, inside the 0.1 m: no closer.
        let near = [uncertain(body(4.95, 2.0, 0.0, Base::Holonomic))];
        let mut cmd = [ahead];
        f.filter(&near, &mut cmd);
        assert!(cmd[0].linear[0] <= 0.0, "{cmd:?}");
    }

    #[test]
    fn a_holonomic_robot_slides_along_a_stopped_one() {
        let f = filter(None);
        let mut stopped = body(0.6, 0.0, 0.0, Base::Holonomic);
        stopped.driven = false;
        let bodies = [body(0.0, 0.0, 0.0, Base::Holonomic), stopped];
        // h = 0.36 - 0.25 = 0.11, the whole share: 1.2 v_x <= 5 * 0.11, v_x <= 0.4583. Asked
        // (1, 1), held back, it keeps right, (1, 1) + 0.5 (1, -1) = (1.5, 0.5), and is projected
        // onto v_x = 0.4583: it slides on along y.
        let mut cmd = [
            Twist2 {
                linear: [1.0, 1.0],
                angular: 0.0,
            },
            Twist2 {
                linear: [1.0, 0.0],
                angular: 0.0,
            },
        ];
        f.filter(&bodies, &mut cmd);
        assert!(
            (cmd[0].linear[0] - 0.55 / 1.2).abs() < 1e-12 && (cmd[0].linear[1] - 0.5).abs() < 1e-12,
            "{cmd:?}"
        );
        assert_eq!(cmd[1], Twist2::ZERO, "a robot not driven is stopped");
    }

    #[test]
    fn the_fence_stops_a_robot_at_its_wall_and_lets_it_back_in() {
        let f = filter(Some([[0.0, 0.0], [5.0, 5.0]]));
        let at_wall = [body(5.0, 2.0, 0.0, Base::Unicycle)];
        let mut cmd = [Twist2 {
            linear: [0.5, 0.0],
            angular: 0.0,
        }];
        f.filter(&at_wall, &mut cmd);
        assert_eq!(cmd[0].linear[0], 0.0);
        let mut back = [Twist2 {
            linear: [-0.5, 0.0],
            angular: 0.0,
        }];
        f.filter(&at_wall, &mut back);
        assert_eq!(back[0].linear[0], -0.5);
        // 0.1 m from the wall: at most 5 * 0.1 = 0.5 m/s towards it.
        let near = [body(4.9, 2.0, 0.0, Base::Unicycle)];
        let mut cmd = [Twist2 {
            linear: [1.0, 0.0],
            angular: 0.0,
        }];
        f.filter(&near, &mut cmd);
        assert!((cmd[0].linear[0] - 0.5).abs() < 1e-9, "{cmd:?}");
    }

    #[test]
    fn robots_driven_at_each_other_never_close_below_the_separation() {
        // Eight robots on a circle, every one driven at full speed through the centre, stepped
        // at 20 Hz: the closest pair never comes nearer than the separation asked.
        let f = filter(None);
        let n = 8;
        let mut bodies: Vec<Body> = (0..n)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / n as f64;
                body(
                    2.0 * a.cos(),
                    2.0 * a.sin(),
                    a + std::f64::consts::PI,
                    Base::Holonomic,
                )
            })
            .collect();
        let mut closest = f64::MAX;
        for _ in 0..400 {
            let mut cmd: Vec<Twist2> = bodies
                .iter()
                .map(|_| Twist2 {
                    linear: [0.5, 0.0],
                    angular: 0.0,
                })
                .collect();
            f.filter(&bodies, &mut cmd);
            for (b, c) in bodies.iter_mut().zip(&cmd) {
                let v = b.pose.to_fixed(c.linear);
                b.pose.x += 0.05 * v[0];
                b.pose.y += 0.05 * v[1];
            }
            let ps: Vec<[f64; 2]> = bodies.iter().map(|b| b.pose.position()).collect();
            closest = closest.min(SafetyFilter::closest_pair(&ps).unwrap().0);
        }
        assert!(closest >= 0.4, "closest {closest}");
        assert!(closest < 0.6, "they did close in: {closest}");
    }

    /// Unicycles driven by their controllers to goals across each other, stepped at 20 Hz.
    fn drive_unicycles(
        starts: &[(f64, f64, f64)],
        goals: &[[f64; 2]],
        stopped: &[bool],
    ) -> (f64, Vec<f64>) {
        drive_unicycles_for(starts, goals, stopped, true, 800)
    }

    /// The same, `ticks` control periods, steering blocked robots along their
    /// [`SafetyFilter::detours`] as the fleet runtime does, or (`detour` false) at their goals.
    fn drive_unicycles_for(
        starts: &[(f64, f64, f64)],
        goals: &[[f64; 2]],
        stopped: &[bool],
        detour: bool,
        ticks: usize,
    ) -> (f64, Vec<f64>) {
        use crate::control::WaypointController;
        use crate::file::Limits;
        let f = filter(None);
        let limits = Limits {
            linear: 0.5,
            angular: 2.0,
            linear_accel: 2.0,
            angular_accel: 8.0,
        };
        let mut bodies: Vec<Body> = starts
            .iter()
            .zip(stopped)
            .map(|(&(x, y, yaw), &s)| Body {
                driven: !s,
                ..body(x, y, yaw, Base::Unicycle)
            })
            .collect();
        let mut ctl: Vec<_> = bodies
            .iter()
            .map(|_| WaypointController::new(Base::Unicycle, limits, 1.0))
            .collect();
        let mut closest = f64::MAX;
        for _ in 0..ticks {
            let intents: Vec<[f64; 2]> = bodies
                .iter()
                .zip(goals)
                .zip(&ctl)
                .map(|((b, g), c)| c.intent(b.pose, *g))
                .collect();
            let detours = if detour {
                f.detours(&bodies, &intents)
            } else {
                vec![None; bodies.len()]
            };
            let mut cmd: Vec<Twist2> = bodies
                .iter()
                .zip(goals)
                .zip(ctl.iter_mut())
                .zip(&detours)
                .map(|(((b, g), c), d)| match d {
                    Some(v) => {
                        let goal = c.goal_at_velocity(b.pose, *v);
                        c.command(b.pose, goal, 0.05)
                    }
                    None => c.command(b.pose, *g, 0.05),
                })
                .collect();
            f.filter(&bodies, &mut cmd);
            for ((b, c), k) in bodies.iter_mut().zip(&cmd).zip(ctl.iter_mut()) {
                k.set_last(*c);
                let mut r = crate::KinematicRobot::new(Base::Unicycle, b.pose);
                r.command = *c;
                r.advance(0.05);
                b.pose = r.pose;
            }
            let ps: Vec<[f64; 2]> = bodies.iter().map(|b| b.pose.position()).collect();
            closest = closest.min(SafetyFilter::closest_pair(&ps).unwrap().0);
        }
        let left = bodies
            .iter()
            .zip(goals)
            .map(|(b, g)| (b.pose.x - g[0]).hypot(b.pose.y - g[1]))
            .collect();
        (closest, left)
    }

    #[test]
    fn crowded_unicycles_crossing_to_random_goals_all_arrive() {
        // Three unicycles at random within a metre, each sent 1.5 to 2.5 m off in a random
        // direction, 200 such crowds: steered along their margins they all arrive within 40 s.
        let mut rng = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut locked, mut locked_blind, mut closest) = (0, 0, f64::MAX);
        for _ in 0..200 {
            let mut starts: Vec<(f64, f64, f64)> = Vec::new();
            while starts.len() < 3 {
                let p = (uniform(), uniform(), std::f64::consts::TAU * uniform());
                if starts.iter().all(|q| (p.0 - q.0).hypot(p.1 - q.1) >= 0.5) {
                    starts.push(p);
                }
            }
            let goals: Vec<[f64; 2]> = starts
                .iter()
                .map(|p| {
                    let (a, r) = (std::f64::consts::TAU * uniform(), 1.5 + uniform());
                    [p.0 + r * a.cos(), p.1 + r * a.sin()]
                })
                .collect();
            // Goals closer than the separation cannot all be reached; draw again.
            if (0..3).any(|i| {
                (i + 1..3)
                    .any(|j| (goals[i][0] - goals[j][0]).hypot(goals[i][1] - goals[j][1]) < 0.6)
            }) {
                continue;
            }
            let (c, left) = drive_unicycles_for(&starts, &goals, &[false; 3], true, 800);
            closest = closest.min(c);
            locked += left.iter().any(|&d| d > 0.05) as usize;
            let (_, left) = drive_unicycles_for(&starts, &goals, &[false; 3], false, 800);
            locked_blind += left.iter().any(|&d| d > 0.05) as usize;
        }
        eprintln!("locked {locked}, without detours {locked_blind}, closest {closest}");
        assert_eq!(locked, 0);
        assert!(closest >= 0.4, "closest {closest}");
    }

    #[test]
    fn unicycles_swapping_places_pass_each_other_at_the_separation() {
        // Head on, each to the other's start: they keep 0.4 m and both arrive.
        let (closest, left) = drive_unicycles(
            &[(0.0, 0.0, 0.0), (3.0, 0.0, std::f64::consts::PI)],
            &[[3.0, 0.0], [0.0, 0.0]],
            &[false, false],
        );
        assert!(closest >= 0.4, "closest {closest}");
        assert!(left.iter().all(|&d| d < 0.05), "left {left:?}");
    }

    #[test]
    fn a_unicycle_facing_a_stopped_robot_gets_round_it() {
        // A robot stands on the straight line to the goal, and another is stopped just beside
        // the start, inside the margin: no lock, the driven one gets round both and arrives.
        let (closest, left) = drive_unicycles(
            &[(0.0, 0.0, 0.0), (1.5, 0.0, 0.0), (0.2, 0.25, 0.0)],
            &[[3.0, 0.0], [1.5, 0.0], [0.2, 0.25]],
            &[false, true, true],
        );
        assert!(left[0] < 0.05, "left {left:?}");
        assert!(
            closest > 0.3,
            "closest {closest}: the start pair only drew apart"
        );
    }
}
