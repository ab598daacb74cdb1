//! The scene catalogue: the built-in scene names, and the one place where a `--scene`
//! argument (a built-in name or a scene file) is read and parsed, whatever its `type`.
//!
//! Above `space` and `scene`: it dispatches on the file's `type` to the boxes reader here
//! or to the robot scene parser (feature `scene`), and returns a [`LoadedScene`] that
//! keeps what it loaded, so that nobody parses a scene twice.

#[cfg(feature = "scene")]
use crate::scene::Scene;
pub use crate::space::LoadSceneError;
use crate::space::{AlignedBox, BoxesSpace, StateSpace};
use serde::Deserialize;
use std::fmt;
use std::sync::Arc;

/// A scene ready to plan in: its name, the space, a fingerprint that two processes can
/// compare to check that they use the same scene, and, for a robot scene, the whole
/// [`Scene`] (start, goal, waypoints) it was read from.
///
/// What the space can do is asked of the space: [`StateSpace::as_boxes`] (here
/// [`LoadedScene::as_boxes`]) for the exact reference space.
///
/// ```
/// let boxes = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
/// assert!(boxes.as_boxes().is_some());
/// let hook = roadmap_monitor::catalogue::load_scene("hook")?;
/// assert!(hook.as_boxes().is_none());
/// assert!(hook.robot().is_some_and(|s| s.start().is_some()));
/// # Ok::<(), roadmap_monitor::catalogue::LoadSceneError>(())
/// ```
#[derive(Clone)]
pub struct LoadedScene {
    /// The built-in name, or the file path it was read from.
    pub name: String,
    /// The configuration space with its validity checker and local planner.
    pub space: Arc<dyn StateSpace + Send + Sync>,
    /// FNV-1a hash of the scene's canonical JSON text.
    pub fingerprint: u64,
    /// The robot scene the space belongs to, when it is one.
    #[cfg(feature = "scene")]
    robot: Option<Arc<Scene>>,
}

impl LoadedScene {
    /// The space as the exact reference space, when it is one (the space's
    /// [`StateSpace::as_boxes`]). O(1).
    ///
    /// ```
    /// let s = roadmap_monitor::catalogue::load_scene("boxes-4d")?;
    /// assert_eq!(s.as_boxes().map(|b| b.obstacles().len()), Some(30));
    /// # Ok::<(), roadmap_monitor::catalogue::LoadSceneError>(())
    /// ```
    pub fn as_boxes(&self) -> Option<&BoxesSpace> {
        self.space.as_boxes()
    }

    /// The robot scene, when the scene is one: the same space as [`space`](Self::space),
    /// with the file's start, goal and waypoints. O(1).
    ///
    /// ```
    /// let s = roadmap_monitor::catalogue::load_scene("maze-2d")?;
    /// assert_eq!(s.robot().map(|r| r.name()), Some("maze-2d"));
    /// assert!(roadmap_monitor::catalogue::load_scene("boxes-2d")?.robot().is_none());
    /// # Ok::<(), roadmap_monitor::catalogue::LoadSceneError>(())
    /// ```
    #[cfg(feature = "scene")]
    pub fn robot(&self) -> Option<&Scene> {
        self.robot.as_deref()
    }
}

impl fmt::Debug for LoadedScene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LoadedScene")
            .field("name", &self.name)
            .field("dimension", &self.space.state_dimension())
            .field("fingerprint", &self.fingerprint)
            .finish()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxesFile {
    #[serde(rename = "type")]
    _kind: String,
    lower: Vec<f64>,
    upper: Vec<f64>,
    #[serde(default)]
    obstacles: Vec<AlignedBox>,
}

/// The largest scene file read: 16 MiB of JSON (a mesh of some 300,000 triangles); the
/// parser holds the whole document as JSON values, several times the text.
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// FNV-1a, 64 bits: a stable fingerprint across machines and versions.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The names of the built-in scenes: the boxes scenes, then (feature `scene`) the robot
/// scenes.
///
/// ```
/// let names = roadmap_monitor::catalogue::builtin_scene_names();
/// assert!(names.contains(&"boxes-2d") && names.contains(&"hook"));
/// ```
pub fn builtin_scene_names() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut names = vec!["boxes-2d", "boxes-4d"];
    #[cfg(feature = "scene")]
    names.extend(crate::scene::builtin_names());
    names
}

/// The JSON text of a built-in scene, or `None` for an unknown name.
///
/// ```
/// assert!(roadmap_monitor::catalogue::builtin_scene_json("boxes-2d").is_some());
/// ```
pub fn builtin_scene_json(name: &str) -> Option<String> {
    match name {
        // Three rooms in a row, joined by narrow doors in two thick walls, with clutter.
        "boxes-2d" => Some(
            r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": [
  {"lower": [0.30, 0.0], "upper": [0.36, 0.60]},
  {"lower": [0.30, 0.63], "upper": [0.36, 1.0]},
  {"lower": [0.64, 0.0], "upper": [0.70, 0.20]},
  {"lower": [0.64, 0.225], "upper": [0.70, 1.0]},
  {"lower": [0.08, 0.15], "upper": [0.22, 0.25]},
  {"lower": [0.10, 0.55], "upper": [0.18, 0.90]},
  {"lower": [0.45, 0.35], "upper": [0.55, 0.45]},
  {"lower": [0.78, 0.55], "upper": [0.92, 0.62]},
  {"lower": [0.80, 0.75], "upper": [0.86, 1.0]}
]}"#
            .to_string(),
        ),
        "boxes-4d" => Some(boxes_4d_json()),
        #[cfg(feature = "scene")]
        other => crate::scene::builtin_json(other),
        #[cfg(not(feature = "scene"))]
        _ => None,
    }
}

/// A 4-D box with 30 obstacles, the benchmark workload: three chambers along the first
/// axis divided by two walls, each with one small square hole, and 18 boxes placed by a
/// fixed generator.
fn boxes_4d_json() -> String {
    use rand::{RngExt, SeedableRng};
    let mut obstacles: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    const HOLE: f64 = 0.025;
    let walls = [
        ((0.30, 0.38), [0.5, 0.5, 0.5]),
        ((0.62, 0.70), [0.25, 0.75, 0.3]),
    ];
    for ((from, to), hole) in walls {
        // The slab minus the hole: for each other axis, the part below and above it.
        for axis in 1..4 {
            for (lo, hi) in [(0.0, hole[axis - 1] - HOLE), (hole[axis - 1] + HOLE, 1.0)] {
                let mut lower = vec![from, 0.0, 0.0, 0.0];
                let mut upper = vec![to, 1.0, 1.0, 1.0];
                lower[axis] = lo;
                upper[axis] = hi;
                // Earlier axes are already covered outside the hole.
                for earlier in 1..axis {
                    lower[earlier] = hole[earlier - 1] - HOLE;
                    upper[earlier] = hole[earlier - 1] + HOLE;
                }
                obstacles.push((lower, upper));
            }
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    while obstacles.len() < 30 {
        let (mut lower, mut upper) = (Vec::new(), Vec::new());
        for _ in 0..4 {
            let centre: f64 = rng.random_range(0.0..1.0);
            let half: f64 = rng.random_range(0.05..0.15);
            lower.push(((centre - half).max(0.0) * 1000.0).round() / 1000.0);
            upper.push(((centre + half).min(1.0) * 1000.0).round() / 1000.0);
        }
        obstacles.push((lower, upper));
    }
    let round = |v: &[f64]| {
        v.iter()
            .map(|x| (x * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>()
    };
    let listed: Vec<String> = obstacles
        .iter()
        .map(|(l, u)| format!("{{\"lower\": {:?}, \"upper\": {:?}}}", round(l), round(u)))
        .collect();
    format!(
        "{{\"type\": \"boxes\", \"lower\": [0, 0, 0, 0], \"upper\": [1, 1, 1, 1], \"obstacles\": [{}]}}",
        listed.join(", ")
    )
}

/// Loads `--scene`: the name of a built-in scene, or the path of a scene file
/// (`docs/scene-format.md`). A name wins over a file of that name.
///
/// # Errors
///
/// An unknown name that is not a readable file lists the built-in names; a bad file names
/// its path, the field and what is wrong.
///
/// ```
/// let scene = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
/// assert_eq!(scene.space.state_dimension(), 2);
/// # Ok::<(), roadmap_monitor::catalogue::LoadSceneError>(())
/// ```
pub fn load_scene(arg: &str) -> Result<LoadedScene, LoadSceneError> {
    if let Some(text) = builtin_scene_json(arg) {
        return parse_scene(arg, &text);
    }
    let path = std::path::Path::new(arg);
    if !path.exists() {
        return Err(LoadSceneError {
            source: arg.to_string(),
            message: format!(
                "no such file, and not a built-in scene (built-in: {})",
                builtin_scene_names().join(", ")
            ),
        });
    }
    let text =
        crate::io::read_text_capped(path, MAX_SCENE_BYTES).map_err(|message| LoadSceneError {
            source: arg.to_string(),
            message,
        })?;
    parse_scene(arg, &text)
}

/// Parses the JSON text of a scene of any `type`; `source` names it in errors (and becomes
/// the [`LoadedScene::name`]).
///
/// ```
/// let s = roadmap_monitor::catalogue::parse_scene("inline", r#"{"type": "boxes", "lower": [0], "upper": [1]}"#)?;
/// assert_eq!(s.space.state_dimension(), 1);
/// let err = roadmap_monitor::catalogue::parse_scene("inline", r#"{"type": "boxes", "lower": [0], "upper": []}"#).unwrap_err();
/// assert!(err.to_string().contains("upper"));
/// # Ok::<(), roadmap_monitor::catalogue::LoadSceneError>(())
/// ```
pub fn parse_scene(source: &str, text: &str) -> Result<LoadedScene, LoadSceneError> {
    let fail = |message: String| LoadSceneError {
        source: source.to_string(),
        message,
    };
    let value = unique_keys_json(text).map_err(fail)?;
    let kind = value
        .get("type")
        .and_then(|t| t.as_str())
        .ok_or_else(|| fail("type: missing or not a string".to_string()))?
        .to_string();
    let canonical = serde_json::to_string(&value).expect("a JSON value serializes");
    let fingerprint = fnv1a(canonical.as_bytes());
    match kind.as_str() {
        "boxes" => {
            let file: BoxesFile = serde_json::from_value(value).map_err(|e| fail(e.to_string()))?;
            let space = BoxesSpace::new(file.lower, file.upper, file.obstacles)
                .map_err(|e| fail(e.to_string()))?;
            Ok(LoadedScene {
                name: source.to_string(),
                space: Arc::new(space),
                fingerprint,
                #[cfg(feature = "scene")]
                robot: None,
            })
        }
        #[cfg(feature = "scene")]
        robot if crate::scene::TYPES.contains(&robot) => {
            let scene = Arc::new(crate::scene::parse_value(source, value)?);
            Ok(LoadedScene {
                name: source.to_string(),
                space: scene.space().clone(),
                fingerprint,
                robot: Some(scene),
            })
        }
        other => Err(fail(format!(
            "type: unknown scene type {other:?} (known: {})",
            known_types().join(", ")
        ))),
    }
}

/// The JSON value of `text`, refused when an object names a key twice (which serde_json
/// would settle silently by the last one): the error names the key's path and line.
fn unique_keys_json(text: &str) -> Result<serde_json::Value, String> {
    use serde::de::{Error, MapAccess, SeqAccess, Visitor};
    use serde_json::Value;
    struct Unique(Value);
    struct UniqueVisitor;
    impl<'de> Visitor<'de> for UniqueVisitor {
        type Value = Value;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a JSON value")
        }
        fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
            Ok(Value::Bool(v))
        }
        fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
            Ok(Value::from(v))
        }
        fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
            Ok(Value::from(v))
        }
        fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
            Ok(Value::from(v))
        }
        fn visit_str<E>(self, v: &str) -> Result<Value, E> {
            Ok(Value::String(v.to_string()))
        }
        fn visit_string<E>(self, v: String) -> Result<Value, E> {
            Ok(Value::String(v))
        }
        fn visit_unit<E>(self) -> Result<Value, E> {
            Ok(Value::Null)
        }
        fn visit_none<E>(self) -> Result<Value, E> {
            Ok(Value::Null)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
            let mut items = Vec::new();
            while let Some(Unique(v)) = seq.next_element()? {
                items.push(v);
            }
            Ok(Value::Array(items))
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
            let mut object = serde_json::Map::new();
            while let Some(key) = map.next_key::<String>()? {
                if object.contains_key(&key) {
                    return Err(A::Error::custom(format!("the key {key:?} is given twice")));
                }
                let Unique(v) = map.next_value()?;
                object.insert(key, v);
            }
            Ok(Value::Object(object))
        }
    }
    impl<'de> Deserialize<'de> for Unique {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            d.deserialize_any(UniqueVisitor).map(Unique)
        }
    }
    let de = &mut serde_json::Deserializer::from_str(text);
    let value = match serde_path_to_error::deserialize::<_, Unique>(&mut *de) {
        Ok(Unique(v)) => v,
        Err(e) => {
            let path = e.path().to_string();
            let inner = e.into_inner();
            return Err(if path.is_empty() || path == "." {
                format!("malformed JSON: {inner}")
            } else {
                format!("{path}: {inner}")
            });
        }
    };
    de.end().map_err(|e| format!("malformed JSON: {e}"))?;
    Ok(value)
}

fn known_types() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut types = vec!["boxes"];
    #[cfg(feature = "scene")]
    types.extend(crate::scene::TYPES);
    types
}
