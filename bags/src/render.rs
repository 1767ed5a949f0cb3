//! [`render_png`] and [`render_gif`]: an episode drawn from its recorded states, the picture a
//! person looks at first. Agents by species (rovers orange discs, drones blue triangles, comms
//! purple squares; faded once inactive), their observation radii (a rover's disc, a station's
//! cover, a drone's square footprint), trails of where they went, POIs by kind (vanilla grey,
//! timed yellow, low-power teal, faint until detected) with a green ring once captured. The PNG
//! is the last state with the whole trails; the GIF animates every state.

use crate::error::BagError;
use env_sim::{AgentState, EnvState, PoiKind, PoiState, Species};
use msgs::markers;
use msgs::std_msgs::ColorRGBA;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans, shipped with the project, so that a picture renders the same anywhere.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// What is drawn besides the states: the world's size and a title.
#[derive(Clone, Debug)]
pub struct Scene {
    pub width: f32,
    pub height: f32,
    /// The head of the side panel: parts joined by " · " (scenario, team), one a line.
    pub title: String,
    /// Steps of an episode, for "step t / T".
    pub steps: u32,
}

const SIZE: (u32, u32) = (980, 720);
const WORLD_PX: f64 = 680.0;
const MARGIN: f64 = 20.0;

fn colour(c: ColorRGBA) -> RGBColor {
    RGBColor(
        (c.r * 255.0) as u8,
        (c.g * 255.0) as u8,
        (c.b * 255.0) as u8,
    )
}

fn species_colour(s: Species) -> RGBColor {
    colour(match s {
        Species::Rover => markers::ROVER,
        Species::Drone => markers::DRONE,
        Species::Comms => markers::COMMS,
    })
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

struct View {
    scale: f64,
    height: f64,
}

impl View {
    fn new(scene: &Scene) -> View {
        let scale = WORLD_PX / (scene.width.max(scene.height).max(1.0) as f64);
        View {
            scale,
            height: scene.height as f64,
        }
    }
    /// Pixel of world point (x, y) in the world's own drawing area (y up becomes y down).
    fn px(&self, x: f32, y: f32) -> (i32, i32) {
        (
            (x as f64 * self.scale).round() as i32,
            ((self.height - y as f64) * self.scale).round() as i32,
        )
    }
    fn len(&self, r: f32) -> i32 {
        (r as f64 * self.scale).round().max(1.0) as i32
    }
}

fn draw_poi(area: &Area, v: &View, p: &PoiState) -> DrawResult {
    let c = v.px(p.x, p.y);
    let base = match p.kind() {
        PoiKind::LowPower => markers::LOW_POWER,
        PoiKind::Timed => markers::TIMED,
        PoiKind::Vanilla => markers::VANILLA,
    };
    let faint = p.hidden() || (p.value <= 0.0 && p.best_score <= 0.0);
    let fill = colour(base).mix(if faint { 0.35 } else { 1.0 });
    let r = 6;
    if p.timed {
        area.draw(&Rectangle::new(
            [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
            fill.filled(),
        ))?;
    } else if p.low_power {
        let diamond = vec![
            (c.0, c.1 - r - 1),
            (c.0 + r + 1, c.1),
            (c.0, c.1 + r + 1),
            (c.0 - r - 1, c.1),
        ];
        area.draw(&Polygon::new(diamond, fill.filled()))?;
    } else {
        area.draw(&Circle::new(c, r, fill.filled()))?;
    }
    if p.best_score > 0.0 {
        area.draw(&Circle::new(
            c,
            r + 4,
            colour(markers::CAPTURED).stroke_width(3),
        ))?;
    }
    Ok(())
}

fn draw_radius(area: &Area, v: &View, a: &AgentState) -> DrawResult {
    if !a.active {
        return Ok(());
    }
    let c = v.px(a.x, a.y);
    let col = species_colour(a.species);
    let r = v.len(a.radius);
    match a.species {
        Species::Drone => {
            area.draw(&Rectangle::new(
                [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
                col.mix(0.05).filled(),
            ))?;
            area.draw(&Rectangle::new(
                [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
                col.mix(0.5).stroke_width(1),
            ))?;
        }
        Species::Comms => {
            area.draw(&Circle::new(c, r, col.mix(0.10).filled()))?;
            area.draw(&Circle::new(c, r, col.mix(0.45).stroke_width(1)))?;
        }
        Species::Rover => {
            area.draw(&Circle::new(c, r, col.mix(0.6).stroke_width(1)))?;
        }
    }
    Ok(())
}

fn draw_agent(area: &Area, v: &View, a: &AgentState) -> DrawResult {
    let c = v.px(a.x, a.y);
    let col = species_colour(a.species);
    let style = if a.active {
        col.filled()
    } else {
        col.mix(0.35).filled()
    };
    let outline = BLACK.mix(if a.active { 0.8 } else { 0.3 }).stroke_width(1);
    match a.species {
        Species::Rover => {
            area.draw(&Circle::new(c, 5, style))?;
            area.draw(&Circle::new(c, 5, outline))?;
        }
        Species::Drone => {
            let tri = vec![(c.0, c.1 - 7), (c.0 + 6, c.1 + 5), (c.0 - 6, c.1 + 5)];
            area.draw(&Polygon::new(tri.clone(), style))?;
            area.draw(&PathElement::new(
                tri.iter().chain(tri.first()).copied().collect::<Vec<_>>(),
                outline,
            ))?;
        }
        Species::Comms => {
            let r = if a.settled { 6 } else { 5 };
            area.draw(&Rectangle::new(
                [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
                style,
            ))?;
            let edge = if a.settled {
                BLACK.stroke_width(2)
            } else {
                outline
            };
            area.draw(&Rectangle::new(
                [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
                edge,
            ))?;
        }
    }
    Ok(())
}

fn legend(area: &Area, scene: &Scene, state: &EnvState) -> DrawResult {
    let x = (MARGIN * 2.0 + WORLD_PX) as i32;
    let font = |size: f64| ("sans-serif", size).into_font();
    let text = |s: String, y: i32, size: f64| -> DrawResult {
        area.draw(&Text::new(s, (x, y), font(size).color(&BLACK)))?;
        Ok(())
    };
    // Legend rows: the symbol at x + 8, its label after it.
    let label = |s: String, y: i32| -> DrawResult {
        area.draw(&Text::new(s, (x + 26, y - 8), font(15.0).color(&BLACK)))?;
        Ok(())
    };
    // The title's parts, one a line: the panel is narrow.
    let mut y = 24;
    for (i, part) in scene.title.split(" · ").enumerate() {
        text(part.to_string(), y, if i == 0 { 20.0 } else { 15.0 })?;
        y += if i == 0 { 28 } else { 22 };
    }
    y += 8;
    let step = format!(
        "episode {}, step {} / {}",
        state.episode, state.step, scene.steps
    );
    text(step, y, 16.0)?;
    let captured = state.pois.iter().filter(|p| p.best_score > 0.0).count();
    text(
        format!("team fitness {:.1}", state.team_fitness),
        y + 28,
        16.0,
    )?;
    let pois = format!("POIs captured {captured} / {}", state.pois.len());
    text(pois, y + 52, 16.0)?;
    let mut y = y + 94;
    let rows: [(&str, Species); 3] = [
        ("rover (radius o)", Species::Rover),
        ("drone (footprint)", Species::Drone),
        ("comms (cover)", Species::Comms),
    ];
    for (name, s) in rows {
        let probe = AgentState {
            agent_id: String::new(),
            species: s,
            x: 0.0,
            y: 0.0,
            z: 0.0,
            radius: 0.0,
            energy: 1.0,
            settled: false,
            active: true,
        };
        draw_agent_at(area, &probe, (x + 8, y))?;
        label(name.into(), y)?;
        y += 26;
    }
    let pois: [(&str, bool, bool); 3] = [
        ("POI", false, false),
        ("timed POI", true, false),
        ("low-power POI", false, true),
    ];
    for (name, timed, low_power) in pois {
        let p = PoiState {
            id: 0,
            timed,
            low_power,
            x: 0.0,
            y: 0.0,
            value: 1.0,
            coupling: 1,
            detected: true,
            best_score: 0.0,
        };
        draw_poi_at(area, &p, (x + 8, y))?;
        label(name.into(), y)?;
        y += 26;
    }
    let ring = (x + 8, y);
    area.draw(&Circle::new(
        ring,
        10,
        colour(markers::CAPTURED).stroke_width(3),
    ))?;
    label("captured".into(), y)?;
    y += 26;
    text("faded: inactive agent,".into(), y - 8, 14.0)?;
    text("undetected low-power POI".into(), y + 10, 14.0)?;
    Ok(())
}

fn draw_agent_at(area: &Area, a: &AgentState, at: (i32, i32)) -> DrawResult {
    let v = View {
        scale: 1.0,
        height: 0.0,
    };
    let moved = AgentState {
        x: at.0 as f32,
        y: -at.1 as f32,
        ..a.clone()
    };
    draw_agent(area, &v, &moved)
}

fn draw_poi_at(area: &Area, p: &PoiState, at: (i32, i32)) -> DrawResult {
    let v = View {
        scale: 1.0,
        height: 0.0,
    };
    let moved = PoiState {
        x: at.0 as f32,
        y: -at.1 as f32,
        ..p.clone()
    };
    draw_poi(area, &v, &moved)
}

/// Draws state `t` of `states` (one episode), with trails over states `0..=t`.
fn draw_frame(root: &Area, scene: &Scene, states: &[EnvState], t: usize) -> DrawResult {
    let v = View::new(scene);
    root.fill(&WHITE)?;
    let (w, h) = (
        (scene.width as f64 * v.scale).round() as u32,
        (scene.height as f64 * v.scale).round() as u32,
    );
    // The world in an area of its own, so that radii and footprints are clipped at its edge.
    let m = MARGIN as i32;
    let world = root.clone().shrink((m, m), (w, h));
    world.fill(&RGBColor(246, 246, 240))?;
    let state = &states[t];
    for a in &state.agents {
        draw_radius(&world, &v, a)?;
    }
    for (k, a) in state.agents.iter().enumerate() {
        let trail: Vec<(i32, i32)> = states[..=t]
            .iter()
            .filter_map(|s| s.agents.get(k))
            .map(|p| v.px(p.x, p.y))
            .collect();
        if trail.len() > 1 {
            world.draw(&PathElement::new(
                trail,
                species_colour(a.species).mix(0.35).stroke_width(1),
            ))?;
        }
    }
    for p in &state.pois {
        draw_poi(&world, &v, p)?;
    }
    for a in &state.agents {
        draw_agent(&world, &v, a)?;
    }
    // Plotters does not clip shapes to an area: white out what spilled past the world's edge.
    let (fw, fh) = (SIZE.0 as i32, SIZE.1 as i32);
    let (right, bottom) = (m + w as i32, m + h as i32);
    for r in [
        [(0, 0), (fw, m)],
        [(0, 0), (m, fh)],
        [(0, bottom), (fw, fh)],
        [(right, 0), (fw, fh)],
    ] {
        root.draw(&Rectangle::new(r, WHITE.filled()))?;
    }
    root.draw(&Rectangle::new(
        [(m, m), (right, bottom)],
        BLACK.mix(0.5).stroke_width(1),
    ))?;
    legend(root, scene, state)
}

fn check(states: &[EnvState]) -> Result<(), BagError> {
    if states.is_empty() {
        return Err(BagError::NoStates);
    }
    Ok(())
}

fn drawn(path: &Path) -> impl FnOnce(Box<dyn std::error::Error>) -> BagError + '_ {
    move |e| BagError::Draw {
        path: path.into(),
        reason: e.to_string(),
    }
}

/// The last state of `states` (one episode) with the whole trails, as a PNG.
pub fn render_png(states: &[EnvState], scene: &Scene, path: &Path) -> Result<(), BagError> {
    check(states)?;
    register();
    let draw = || -> DrawResult {
        let area = BitMapBackend::new(path, SIZE).into_drawing_area();
        draw_frame(&area, scene, states, states.len() - 1)?;
        area.present()?;
        Ok(())
    };
    draw().map_err(drawn(path))
}

/// Every state of `states` (one episode), `frame_ms` each, as an animated GIF; the last state
/// stays up for two seconds.
pub fn render_gif(
    states: &[EnvState],
    scene: &Scene,
    path: &Path,
    frame_ms: u32,
) -> Result<(), BagError> {
    check(states)?;
    register();
    let draw = || -> DrawResult {
        let area = BitMapBackend::gif(path, SIZE, frame_ms)?.into_drawing_area();
        for t in 0..states.len() {
            draw_frame(&area, scene, states, t)?;
            area.present()?;
        }
        for _ in 0..(2000 / frame_ms.max(1)).min(20) {
            draw_frame(&area, scene, states, states.len() - 1)?;
            area.present()?;
        }
        Ok(())
    };
    draw().map_err(drawn(path))
}
