//! The built-in scenes, modeled on the paper's environments, as scene-file JSON.

use serde_json::{Value, json};
use std::f64::consts::FRAC_PI_2;

/// Names of the built-in robot scenes.
pub(crate) const NAMES: [&str; 6] = [
    "hook",
    "maze",
    "serial-walls",
    "hook-2d",
    "maze-2d",
    "serial-walls-2d",
];

fn bx3(lo: [f64; 3], hi: [f64; 3]) -> Value {
    json!({"shape": "box", "lower": lo, "upper": hi})
}

fn bx2(lo: [f64; 2], hi: [f64; 2]) -> Value {
    json!({"shape": "box", "lower": lo, "upper": hi})
}

/// Six slabs of thickness 1 around the box [lo, hi].
fn shell3(lo: [f64; 3], hi: [f64; 3]) -> Vec<Value> {
    let mut out = Vec::new();
    for axis in 0..3 {
        let (mut a_lo, mut a_hi) = (
            [lo[0] - 1.0, lo[1] - 1.0, lo[2] - 1.0],
            [hi[0] + 1.0, hi[1] + 1.0, hi[2] + 1.0],
        );
        a_hi[axis] = lo[axis];
        out.push(bx3(a_lo, a_hi));
        a_lo[axis] = hi[axis];
        a_hi[axis] = hi[axis] + 1.0;
        out.push(bx3(a_lo, a_hi));
    }
    out
}

fn shell2(lo: [f64; 2], hi: [f64; 2]) -> Vec<Value> {
    let mut out = Vec::new();
    for axis in 0..2 {
        let (mut a_lo, mut a_hi) = ([lo[0] - 1.0, lo[1] - 1.0], [hi[0] + 1.0, hi[1] + 1.0]);
        a_hi[axis] = lo[axis];
        out.push(bx2(a_lo, a_hi));
        a_lo[axis] = hi[axis];
        a_hi[axis] = hi[axis] + 1.0;
        out.push(bx2(a_lo, a_hi));
    }
    out
}

/// A wall across x over [x0, x1], spanning y and z in [lo, hi], with a rectangular hole
/// [y0, y1] x [z0, z1]: four boxes.
fn wall3(x0: f64, x1: f64, lo: f64, hi: f64, hole: [f64; 4]) -> Vec<Value> {
    let [y0, y1, z0, z1] = hole;
    vec![
        bx3([x0, lo, lo], [x1, y0, hi]),
        bx3([x0, y1, lo], [x1, hi, hi]),
        bx3([x0, y0, lo], [x1, y1, z0]),
        bx3([x0, y0, z1], [x1, y1, hi]),
    ]
}

/// A wall across x over [x0, x1], spanning y in [lo, hi], with a gap [y0, y1].
fn wall2(x0: f64, x1: f64, lo: f64, hi: f64, gap: [f64; 2]) -> Vec<Value> {
    vec![bx2([x0, lo], [x1, gap[0]]), bx2([x0, gap[1]], [x1, hi])]
}

fn hook() -> Value {
    let (lo, hi) = ([0.0, 0.0, 0.0], [9.0, 4.0, 4.0]);
    let mut obstacles = shell3(lo, hi);
    // Slot 1 is wide in y and low in z; slot 2 is narrow in y and tall in z, so that the
    // hook must roll a quarter turn between the walls.
    obstacles.extend(wall3(2.8, 3.2, -1.0, 5.0, [0.4, 1.5, 1.7, 2.3]));
    obstacles.extend(wall3(5.8, 6.2, -1.0, 5.0, [2.7, 3.3, 1.4, 2.5]));
    let r = [0.0, FRAC_PI_2, 0.0]; // long bar upright
    let roll = [FRAC_PI_2, 0.0, 0.0]; // arm along +z
    json!({
        "type": "rigid-body",
        "description": "hook: three chambers divided by two walls with narrow slots at a quarter turn from each other; an L-shaped hook must pass both, rolling between them",
        "lower": lo, "upper": hi,
        "robot": {"parts": [
            {"shape": "box", "half_extents": [0.8, 0.1, 0.1]},
            {"shape": "box", "half_extents": [0.1, 0.3, 0.1], "position": [0.7, 0.2, 0.0]}
        ]},
        "obstacles": obstacles,
        "resolution": 0.02,
        "tolerance": 0.001,
        "waypoints": [
            [1.2, 2.0, 2.0, r[0], r[1], r[2]],
            [1.2, 2.0, 2.0, 0.0, 0.0, 0.0],
            [1.2, 0.75, 2.0, 0.0, 0.0, 0.0],
            [4.5, 0.75, 2.0, 0.0, 0.0, 0.0],
            [4.5, 2.0, 2.0, 0.0, 0.0, 0.0],
            [4.5, 2.0, 2.0, roll[0], roll[1], roll[2]],
            [4.5, 3.0, 1.75, roll[0], roll[1], roll[2]],
            [7.8, 3.0, 1.75, roll[0], roll[1], roll[2]],
            [7.8, 2.0, 2.0, roll[0], roll[1], roll[2]],
            [7.8, 2.0, 2.0, r[0], r[1], r[2]]
        ]
    })
}

fn hook_2d() -> Value {
    let (lo, hi) = ([0.0, 0.0], [9.0, 4.0]);
    let mut obstacles = shell2(lo, hi);
    obstacles.extend(wall2(2.8, 3.2, -1.0, 5.0, [0.5, 1.4]));
    obstacles.extend(wall2(5.8, 6.2, -1.0, 5.0, [2.6, 3.5]));
    json!({
        "type": "planar",
        "description": "hook-2d: three rooms divided by two walls with narrow gaps; an L-shaped body must lie flat to pass",
        "lower": lo, "upper": hi,
        "robot": {"parts": [
            {"shape": "box", "half_extents": [0.8, 0.1]},
            {"shape": "box", "half_extents": [0.1, 0.3], "position": [0.7, 0.2]}
        ]},
        "obstacles": obstacles,
        "resolution": 0.02,
        "tolerance": 0.001,
        "waypoints": [
            [1.2, 2.0, FRAC_PI_2],
            [1.2, 2.0, 0.0],
            [1.2, 0.75, 0.0],
            [4.5, 0.75, 0.0],
            [4.5, 2.85, 0.0],
            [7.8, 2.85, 0.0],
            [7.8, 2.0, FRAC_PI_2]
        ]
    })
}

/// The maze's free cells (x, y, layer; layer 4 is the top), main path first.
const MAZE_PATH: [[i32; 3]; 23] = [
    [0, 0, 4],
    [1, 0, 4],
    [2, 0, 4],
    [2, 1, 4],
    [2, 2, 4],
    [2, 2, 3],
    [3, 2, 3],
    [4, 2, 3],
    [4, 3, 3],
    [4, 4, 3],
    [4, 4, 2],
    [3, 4, 2],
    [2, 4, 2],
    [1, 4, 2],
    [1, 3, 2],
    [1, 3, 1],
    [1, 2, 1],
    [1, 1, 1],
    [2, 1, 1],
    [3, 1, 1],
    [3, 1, 0],
    [3, 0, 0],
    [4, 0, 0],
];

/// Dead ends hanging off the main path.
const MAZE_DEAD_ENDS: [[i32; 3]; 8] = [
    [0, 1, 4],
    [0, 2, 4],
    [1, 2, 3],
    [1, 1, 3],
    [0, 4, 2],
    [4, 1, 1],
    [4, 2, 1],
    [3, 2, 0],
];

/// Waypoints through cell centres along a path of cells, turning in place (about z) at
/// each change of horizontal direction. `turn(angle)` gives the orientation values.
fn cell_waypoints(
    path: &[[i32; 3]],
    centre: impl Fn([i32; 3]) -> Vec<f64>,
    turn: impl Fn(f64) -> Vec<f64>,
) -> Vec<Vec<f64>> {
    let heading = |a: [i32; 3], b: [i32; 3]| -> Option<f64> {
        match (b[0] - a[0], b[1] - a[1]) {
            (1, 0) => Some(0.0),
            (-1, 0) => Some(std::f64::consts::PI),
            (0, 1) => Some(FRAC_PI_2),
            (0, -1) => Some(-FRAC_PI_2),
            _ => None,
        }
    };
    let mut angle = path
        .windows(2)
        .find_map(|w| heading(w[0], w[1]))
        .unwrap_or(0.0);
    let at = |c: [i32; 3], a: f64| {
        let mut q = centre(c);
        q.extend(turn(a));
        q
    };
    let delta = |i: usize| {
        let (a, b) = (path[i], path[i + 1]);
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
    };
    let mut out = vec![at(path[0], angle)];
    for i in 1..path.len().saturating_sub(1) {
        if delta(i) != delta(i - 1) {
            out.push(at(path[i], angle));
            if let Some(h) = heading(path[i], path[i + 1])
                && h != angle
            {
                angle = h;
                out.push(at(path[i], angle));
            }
        }
    }
    out.push(at(path[path.len() - 1], angle));
    out
}

fn maze() -> Value {
    let n = 5;
    let mut free = std::collections::HashSet::new();
    for c in MAZE_PATH.iter().chain(&MAZE_DEAD_ENDS) {
        free.insert(*c);
    }
    let (lo, hi) = ([0.0, 0.0, 0.0], [5.0, 5.0, 5.0]);
    let mut obstacles = shell3(lo, hi);
    // Solid cells, merged into runs along x.
    for z in 0..n {
        for y in 0..n {
            let mut x = 0;
            while x < n {
                if free.contains(&[x, y, z]) {
                    x += 1;
                    continue;
                }
                let start = x;
                while x < n && !free.contains(&[x, y, z]) {
                    x += 1;
                }
                obstacles.push(bx3(
                    [start as f64, y as f64, z as f64],
                    [x as f64, (y + 1) as f64, (z + 1) as f64],
                ));
            }
        }
    }
    let waypoints = cell_waypoints(
        &MAZE_PATH,
        |c| vec![c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5],
        |a| vec![0.0, 0.0, a],
    );
    json!({
        "type": "rigid-body",
        "description": "maze: unit-wide tunnels through a 5x5x5 block, some of them dead ends, from the top layer to the bottom one; an L-shaped body",
        "lower": lo, "upper": hi,
        "robot": {"parts": [
            {"shape": "box", "half_extents": [0.38, 0.08, 0.08]},
            {"shape": "box", "half_extents": [0.08, 0.16, 0.08], "position": [0.3, 0.1, 0.0]}
        ]},
        "obstacles": obstacles,
        "resolution": 0.01,
        "tolerance": 0.0005,
        "waypoints": waypoints
    })
}

/// The 2-D maze, row by row from the top (y = 6); `#` is solid.
const MAZE_2D: [&str; 7] = [
    "...#...", "##.#.#.", "...#.#.", ".###.#.", ".....#.", "#.####.", "...#...",
];

/// The 2-D maze's path of cells from the top left to the bottom right, as (x, y).
fn maze_2d_path() -> Vec<[i32; 3]> {
    let free = |x: i32, y: i32| {
        (0..7).contains(&x)
            && (0..7).contains(&y)
            && MAZE_2D[(6 - y) as usize].as_bytes()[x as usize] == b'.'
    };
    // Breadth-first search from (0, 6) to (6, 0).
    let mut prev = std::collections::HashMap::new();
    let mut queue = std::collections::VecDeque::from([(0, 6)]);
    prev.insert((0, 6), (0, 6));
    while let Some((x, y)) = queue.pop_front() {
        for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (nx, ny) = (x + dx, y + dy);
            if free(nx, ny) && !prev.contains_key(&(nx, ny)) {
                prev.insert((nx, ny), (x, y));
                queue.push_back((nx, ny));
            }
        }
    }
    let mut path = vec![[6, 0, 0]];
    let mut at = (6, 0);
    while at != (0, 6) {
        at = prev[&at];
        path.push([at.0, at.1, 0]);
    }
    path.reverse();
    path
}

fn maze_2d() -> Value {
    let (lo, hi) = ([0.0, 0.0], [7.0, 7.0]);
    let mut obstacles = shell2(lo, hi);
    for (row, line) in MAZE_2D.iter().enumerate() {
        let y = 6 - row as i32;
        let bytes = line.as_bytes();
        let mut x = 0;
        while x < 7 {
            if bytes[x] != b'#' {
                x += 1;
                continue;
            }
            let start = x;
            while x < 7 && bytes[x] == b'#' {
                x += 1;
            }
            obstacles.push(bx2([start as f64, y as f64], [x as f64, (y + 1) as f64]));
        }
    }
    let waypoints = cell_waypoints(
        &maze_2d_path(),
        |c| vec![c[0] as f64 + 0.5, c[1] as f64 + 0.5],
        |a| vec![a],
    );
    json!({
        "type": "planar",
        "description": "maze-2d: unit-wide corridors in a 7x7 grid with dead ends, from the top left to the bottom right",
        "lower": lo, "upper": hi,
        "robot": {"parts": [
            {"shape": "box", "half_extents": [0.38, 0.08]},
            {"shape": "box", "half_extents": [0.08, 0.16], "position": [0.3, 0.1]}
        ]},
        "obstacles": obstacles,
        "resolution": 0.01,
        "tolerance": 0.0005,
        "waypoints": waypoints
    })
}

/// Hole centres (y, z) of the four serial walls at x = 3, 6, 9, 12.
const SERIAL_HOLES: [[f64; 2]; 4] = [[0.8, 0.8], [2.2, 2.2], [0.8, 2.2], [2.2, 0.8]];

fn serial_walls() -> Value {
    let (lo, hi) = ([0.0, 0.0, 0.0], [15.0, 3.0, 3.0]);
    let mut obstacles = shell3(lo, hi);
    let h = 0.4; // half the hole's side
    for (i, [y, z]) in SERIAL_HOLES.iter().enumerate() {
        let x = 3.0 * (i + 1) as f64;
        obstacles.extend(wall3(
            x - 0.15,
            x + 0.15,
            -1.0,
            4.0,
            [y - h, y + h, z - h, z + h],
        ));
    }
    let mut waypoints = vec![
        vec![1.3, 1.5, 1.5, 0.0, 0.0, FRAC_PI_2, 0.8],
        vec![1.3, 1.5, 1.5, 0.0, 0.0, 0.0, 0.0],
    ];
    for (i, [y, z]) in SERIAL_HOLES.iter().enumerate() {
        let x = 3.0 * (i + 1) as f64;
        waypoints.push(vec![x - 1.45, *y, *z, 0.0, 0.0, 0.0, 0.0]);
        waypoints.push(vec![x + 0.75, *y, *z, 0.0, 0.0, 0.0, 0.0]);
    }
    waypoints.push(vec![13.6, 1.5, 1.5, 0.0, 0.0, 0.0, 0.0]);
    waypoints.push(vec![13.6, 1.5, 1.5, 0.0, 0.0, FRAC_PI_2, -0.8]);
    json!({
        "type": "chain",
        "description": "serial-walls: five chambers divided by four walls with small square holes; a two-link robot with 7 DOF (free base and one revolute joint)",
        "lower": lo, "upper": hi,
        "robot": {
            "parts": [
                {"shape": "box", "half_extents": [0.4, 0.12, 0.12]},
                {"shape": "box", "half_extents": [0.35, 0.12, 0.12], "position": [0.35, 0.0, 0.0], "link": 1}
            ],
            "joints": [
                {"parent": 0, "position": [0.4, 0.0, 0.0], "axis": [0.0, 0.0, 1.0], "lower": -FRAC_PI_2, "upper": FRAC_PI_2}
            ]
        },
        "obstacles": obstacles,
        "resolution": 0.02,
        "tolerance": 0.001,
        "waypoints": waypoints
    })
}

fn serial_walls_2d() -> Value {
    let (lo, hi) = ([0.0, 0.0], [15.0, 3.0]);
    let mut obstacles = shell2(lo, hi);
    for (i, [y, _]) in SERIAL_HOLES.iter().enumerate() {
        let x = 3.0 * (i + 1) as f64;
        obstacles.extend(wall2(x - 0.15, x + 0.15, -1.0, 4.0, [y - 0.4, y + 0.4]));
    }
    let mut waypoints = vec![vec![1.5, 1.5, FRAC_PI_2], vec![1.5, 1.5, 0.0]];
    for (i, [y, _]) in SERIAL_HOLES.iter().enumerate() {
        let x = 3.0 * (i + 1) as f64;
        waypoints.push(vec![x - 1.1, *y, 0.0]);
        waypoints.push(vec![x + 1.1, *y, 0.0]);
    }
    waypoints.push(vec![13.5, 1.5, 0.0]);
    waypoints.push(vec![13.5, 1.5, FRAC_PI_2]);
    json!({
        "type": "planar",
        "description": "serial-walls-2d: five rooms divided by four walls with small gaps; a bar must lie flat to pass each",
        "lower": lo, "upper": hi,
        "robot": {"parts": [{"shape": "box", "half_extents": [0.75, 0.12]}]},
        "obstacles": obstacles,
        "resolution": 0.02,
        "tolerance": 0.001,
        "waypoints": waypoints
    })
}

/// The JSON value of a built-in robot scene.
pub(crate) fn json(name: &str) -> Option<Value> {
    Some(match name {
        "hook" => hook(),
        "hook-2d" => hook_2d(),
        "maze" => maze(),
        "maze-2d" => maze_2d(),
        "serial-walls" => serial_walls(),
        "serial-walls-2d" => serial_walls_2d(),
        _ => return None,
    })
}
