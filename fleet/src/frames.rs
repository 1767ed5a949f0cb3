//! The arena's fixed frame and the scenario's world. A lab's poses come in its `map` frame
//! (REP 105: fixed, metres, x forward / east, y left / north, counter-clockwise yaw); a policy
//! reads and acts in world units on the scenario's `W x H` rectangle with its origin in a corner.
//! The fleet file says how one sits in the other: where world (0, 0) is in `map`, how many metres
//! one world unit is, and how far the world's x axis is turned from `map`'s.

/// World units <-> `map` metres: `p_map = origin + R(yaw) * metres_per_unit * p_world`.
#[derive(Clone, Debug, PartialEq)]
pub struct MapFrame {
    /// The fixed frame's id, written into every pose and marker the fleet sends (`map`).
    pub frame_id: String,
    /// World (0, 0) in `map`, metres.
    pub origin: [f64; 2],
    /// Metres of one world unit (positions, radii, drone heights).
    pub metres_per_unit: f64,
    /// The world's x axis in `map`, radians counter-clockwise from `map`'s x.
    pub yaw: f64,
}

impl Default for MapFrame {
    /// `map`, world (0, 0) at its origin, one unit a metre, axes aligned.
    fn default() -> Self {
        MapFrame {
            frame_id: "map".into(),
            origin: [0.0, 0.0],
            metres_per_unit: 1.0,
            yaw: 0.0,
        }
    }
}

impl MapFrame {
    /// A world position in `map`, metres.
    pub fn to_map(&self, world: [f32; 2]) -> [f64; 2] {
        let [x, y] = [world[0] as f64, world[1] as f64];
        let (s, c) = self.yaw.sin_cos();
        let k = self.metres_per_unit;
        [
            self.origin[0] + k * (c * x - s * y),
            self.origin[1] + k * (s * x + c * y),
        ]
    }

    /// A `map` position (metres) in world units.
    pub fn to_world(&self, map: [f64; 2]) -> [f32; 2] {
        let (dx, dy) = (map[0] - self.origin[0], map[1] - self.origin[1]);
        let (s, c) = self.yaw.sin_cos();
        let k = self.metres_per_unit;
        [
            ((c * dx + s * dy) / k) as f32,
            ((-s * dx + c * dy) / k) as f32,
        ]
    }

    /// A world displacement (a policy's move) in `map` metres: turned and scaled, not shifted.
    pub fn displacement_to_map(&self, d: [f32; 2]) -> [f64; 2] {
        let o = self.to_map([0.0, 0.0]);
        let p = self.to_map(d);
        [p[0] - o[0], p[1] - o[1]]
    }

    /// A length (a radius, a height) in metres.
    pub fn length_to_map(&self, units: f32) -> f64 {
        units as f64 * self.metres_per_unit
    }

    /// A length in metres as world units.
    pub fn length_to_world(&self, metres: f64) -> f32 {
        (metres / self.metres_per_unit) as f32
    }

    /// A heading in `map` (yaw, radians) as a heading in the world.
    pub fn heading_to_world(&self, yaw_map: f64) -> f64 {
        wrap_angle(yaw_map - self.yaw)
    }
}

/// An angle in (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a.rem_euclid(t);
    if w > std::f64::consts::PI { w - t } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lab() -> MapFrame {
        MapFrame {
            frame_id: "map".into(),
            origin: [2.0, -1.0],
            metres_per_unit: 0.1,
            yaw: std::f64::consts::FRAC_PI_2,
        }
    }

    #[test]
    fn hand_computed_points() {
        let f = lab();
        // World (10, 0): 1 m along the world's x, which points along map's y.
        let p = f.to_map([10.0, 0.0]);
        assert!(
            (p[0] - 2.0).abs() < 1e-12 && (p[1] - 0.0).abs() < 1e-12,
            "{p:?}"
        );
        // World (0, 20): 2 m along the world's y, which points along map's -x.
        let p = f.to_map([0.0, 20.0]);
        assert!(
            (p[0] - 0.0).abs() < 1e-12 && (p[1] + 1.0).abs() < 1e-12,
            "{p:?}"
        );
        let d = f.displacement_to_map([1.0, 0.0]);
        assert!(d[0].abs() < 1e-12 && (d[1] - 0.1).abs() < 1e-12, "{d:?}");
        assert_eq!(f.length_to_map(5.0), 0.5);
        assert!(
            (f.heading_to_world(std::f64::consts::PI) - std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
    }

    #[test]
    fn world_to_map_and_back_is_the_identity() {
        let f = lab();
        for &(x, y) in &[(0.0f32, 0.0f32), (50.0, 50.0), (12.5, 37.25), (49.9, 0.1)] {
            let back = f.to_world(f.to_map([x, y]));
            assert!(
                (back[0] - x).abs() < 1e-4 && (back[1] - y).abs() < 1e-4,
                "{x} {y} -> {back:?}"
            );
        }
    }

    #[test]
    fn angles_wrap_into_minus_pi_pi() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }
}
