//! Comparing two roadmaps over the same C-space: how far each covers and connects what
//! the other does (docs/metrics.md gives the definitions).

use crate::config::UsableBasis;
use crate::error::BuildError;
use crate::report::Figures;
use crate::roadmap::Roadmap;
use crate::visibility::Visibility;
use crate::{Monitor, MonitorConfig};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;

/// What two roadmaps say of each other, in both directions (revealing, trapped and
/// spanning counts, efficiency, similarities), and the figures of each alone.
///
/// ```
/// use roadmap_monitor::compare::compare;
/// use roadmap_monitor::io::parse_roadmap;
/// use roadmap_monitor::{space::BoxesSpace, UsableBasis};
///
/// let space = BoxesSpace::unit(1);
/// let a = parse_roadmap("a", r#"{"nodes": [{"id": 0, "q": [0.1]}, {"id": 1, "q": [0.2]}], "edges": [[0, 1]]}"#)?;
/// let b = parse_roadmap("b", r#"{"nodes": [{"id": 0, "q": [0.9]}]}"#)?;
/// let c = compare(&space, &a, &b, &[], 0.01, UsableBasis::Largest)?;
/// assert_eq!((c.a_to_b.revealing, c.b_to_a.revealing), (0, 0)); // an empty box: all see all
/// assert!(c.similar);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Figures of `a` against `b`.
    pub a_to_b: Direction,
    /// Figures of `b` against `a`.
    pub b_to_a: Direction,
    /// Node and path similarity are 1 in both directions.
    pub similar: bool,
    /// The figures of `a` alone.
    pub a: Figures,
    /// The figures of `b` alone.
    pub b: Figures,
    /// Visibility queries made.
    pub oracle_calls: u64,
}

/// What roadmap `x` shows that roadmap `y` misses (one direction, `x -> y`).
///
/// ```
/// let d = roadmap_monitor::compare::Direction::default();
/// assert_eq!(d.spanning, 0);
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Direction {
    /// Nodes of `x` in usable components of `x` visible to no node of a usable component
    /// of `y` (the paper's Coverage x->y).
    pub revealing: u64,
    /// Nodes of `x` visible to no node of a usable component of `x` nor of `y`.
    pub trapped: u64,
    /// Usable components of `x` that see at least two distinct usable components of `y`
    /// (the paper's Connectivity x->y).
    pub spanning: u64,
    /// efficiency(x) / efficiency(y); `None` when efficiency(y) is 0.
    pub efficiency_ratio: Option<f64>,
    /// Fraction of nodes of `x` visible to at least one node of `y`.
    pub node_similarity: f64,
    /// Fraction of edges of `x` whose two ends both see one component of `y`.
    pub edge_similarity: f64,
    /// Fraction of pairs of distinct nodes in one component of `x` that both see one
    /// usable component of `y`.
    pub path_similarity: f64,
}

impl Comparison {
    /// One JSON object with the pair's figures by direction (`revealing_a_to_b`, ...),
    /// `similar`, and each roadmap's own figures under `a` and `b` (witness figures left out when there are no
    /// witnesses).
    ///
    /// ```
    /// # use roadmap_monitor::{compare::compare, io::parse_roadmap, space::BoxesSpace, UsableBasis};
    /// # let a = parse_roadmap("a", r#"{"nodes": [{"id": 0, "q": [0.1]}]}"#)?;
    /// let c = compare(&BoxesSpace::unit(1), &a, &a, &[], 0.01, UsableBasis::Largest)?;
    /// let v = c.to_json();
    /// assert_eq!(v["revealing_b_to_a"], 0);
    /// assert!(v["a"].get("coverage").is_none());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn to_json(&self) -> serde_json::Value {
        let mut map = serde_json::Map::new();
        for (suffix, d) in [("a_to_b", &self.a_to_b), ("b_to_a", &self.b_to_a)] {
            map.insert(format!("revealing_{suffix}"), d.revealing.into());
            map.insert(format!("trapped_{suffix}"), d.trapped.into());
            map.insert(format!("spanning_{suffix}"), d.spanning.into());
            map.insert(
                format!("efficiency_ratio_{suffix}"),
                d.efficiency_ratio
                    .map_or(serde_json::Value::Null, Into::into),
            );
            map.insert(
                format!("node_similarity_{suffix}"),
                d.node_similarity.into(),
            );
            map.insert(
                format!("edge_similarity_{suffix}"),
                d.edge_similarity.into(),
            );
            map.insert(
                format!("path_similarity_{suffix}"),
                d.path_similarity.into(),
            );
        }
        map.insert("similar".into(), self.similar.into());
        for (name, f) in [("a", &self.a), ("b", &self.b)] {
            let mut figures = f.to_json();
            if f.witnesses == 0 {
                for key in [
                    "witnesses",
                    "witness_connectable",
                    "coverage",
                    "witness_queries",
                    "connectivity",
                ] {
                    figures.remove(key);
                }
            }
            map.insert(name.into(), serde_json::Value::Object(figures));
        }
        map.insert("oracle_calls".into(), self.oracle_calls.into());
        serde_json::Value::Object(map)
    }
}

/// Why two roadmaps could not be compared: names the map (`a` or `b`) and the item.
///
/// ```
/// use roadmap_monitor::{compare::compare, io::parse_roadmap, space::BoxesSpace, UsableBasis};
/// let bad = parse_roadmap("a", r#"{"nodes": [{"id": 0, "q": [0.1]}], "edges": [[0, 4]]}"#).unwrap();
/// let err = compare(&BoxesSpace::unit(1), &bad, &bad, &[], 0.01, UsableBasis::Largest).unwrap_err();
/// assert_eq!(err.to_string(), "a: edges[0]: edge endpoint 4 is not a node");
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct CompareError {
    /// `a`, `b`, or `witnesses`.
    pub map: &'static str,
    /// The item at fault, such as `nodes[3].q`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CompareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.map, self.message)
        } else {
            write!(f, "{}: {}: {}", self.map, self.field, self.message)
        }
    }
}

impl std::error::Error for CompareError {}

/// One roadmap, indexed: components, usable components, adjacency.
struct Indexed<'a> {
    map: &'a Roadmap,
    figures: Figures,
    /// Component of each node (dense labels).
    component: Vec<u32>,
    members: Vec<Vec<u32>>,
    usable: Vec<bool>,
    index_of: HashMap<u64, u32>,
    neighbours: Vec<Vec<u32>>,
}

fn index<'a, V: Visibility>(
    name: &'static str,
    map: &'a Roadmap,
    visibility: &V,
    config: &MonitorConfig,
) -> Result<(Indexed<'a>, u64), CompareError> {
    let fail = |field: String, message: String| CompareError {
        map: name,
        field,
        message,
    };
    let mut monitor = Monitor::new(config.clone(), visibility).map_err(|e| match e {
        BuildError::Witness { index, error } => CompareError {
            map: "witnesses",
            field: format!("witnesses[{index}]"),
            message: error.to_string(),
        },
        other => fail(String::new(), other.to_string()),
    })?;
    for (i, node) in map.nodes.iter().enumerate() {
        monitor.add_node(node.id, &node.q).map_err(|e| {
            let field = if matches!(e, crate::AddNodeError::Configuration { .. }) {
                "q"
            } else {
                "id"
            };
            fail(format!("nodes[{i}].{field}"), e.to_string())
        })?;
    }
    let index_of: HashMap<u64, u32> = map
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id, i as u32))
        .collect();
    let mut neighbours = vec![Vec::new(); map.nodes.len()];
    let mut parent: Vec<u32> = (0..map.nodes.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for (i, [a, b]) in map.edges.iter().enumerate() {
        if monitor
            .add_edge(*a, *b)
            .map_err(|e| fail(format!("edges[{i}]"), e.to_string()))?
        {
            let (ia, ib) = (index_of[a], index_of[b]);
            neighbours[ia as usize].push(ib);
            neighbours[ib as usize].push(ia);
            let (ra, rb) = (find(&mut parent, ia), find(&mut parent, ib));
            parent[ra as usize] = rb;
        }
    }
    let figures = monitor.figures();
    let mut label: HashMap<u32, u32> = HashMap::new();
    let mut component = Vec::with_capacity(map.nodes.len());
    let mut members: Vec<Vec<u32>> = Vec::new();
    for i in 0..map.nodes.len() as u32 {
        let root = find(&mut parent, i);
        let next = label.len() as u32;
        let c = *label.entry(root).or_insert(next);
        if c as usize == members.len() {
            members.push(Vec::new());
        }
        members[c as usize].push(i);
        component.push(c);
    }
    let largest = members.iter().map(Vec::len).max().unwrap_or(0);
    let basis = match config.usable_basis() {
        UsableBasis::Largest => largest,
        UsableBasis::Total => map.nodes.len(),
    };
    let threshold = config.usable_fraction() * basis as f64;
    let usable = members
        .iter()
        .map(|m| !m.is_empty() && m.len() as f64 >= threshold)
        .collect();
    Ok((
        Indexed {
            map,
            figures,
            component,
            members,
            usable,
            index_of,
            neighbours,
        },
        monitor.oracle_calls(),
    ))
}

/// Which components of `to` each node of `from` sees, asking each (node, component) pair
/// by scanning the component's nodes in order up to the first visible one; answers are
/// shared between the directions through `asked` so that no pair is asked twice.
struct Sightings<'v, V> {
    visibility: &'v V,
    calls: u64,
    /// (node index in a, node index in b) -> visible; only pairs actually asked.
    between: PairMemo,
    /// Pairs of nodes of one map (a first, then b), smaller index first.
    within: [HashMap<(u32, u32), bool>; 2],
}

impl<V: Visibility> Sightings<'_, V> {
    /// Whether node `n` of `x` sees node `m` of `y`; `x_is_a` orients the memo key.
    fn sees(&mut self, x: &Indexed, n: u32, y: &Indexed, m: u32, x_is_a: bool) -> bool {
        let (nn, mm) = (&x.map.nodes[n as usize], &y.map.nodes[m as usize]);
        if nn.id == mm.id && nn.q == mm.q {
            return true; // the same node, in both maps
        }
        // An edge of either map proves visibility, between nodes the maps share: an edge
        // of `map` from its own node `own` to the node of `map` that is `other`.
        let shared_edge = |map: &Indexed, own: u32, other: &crate::roadmap::RoadmapNode| {
            let around = &map.neighbours[own as usize];
            !around.is_empty()
                && map
                    .index_of
                    .get(&other.id)
                    .is_some_and(|&j| map.map.nodes[j as usize].q == other.q && around.contains(&j))
        };
        if shared_edge(x, n, mm) || shared_edge(y, m, nn) {
            return true;
        }
        let key = if x_is_a { (n, m) } else { (m, n) };
        if let Some(answer) = self.between.get(key) {
            return answer;
        }
        self.calls += 1;
        // Both nodes passed the monitor's bounds check in `index`.
        let answer = self.visibility.visible_inside(&nn.q, &mm.q);
        self.between.insert(key, answer);
        answer
    }

    /// For each node of `x`: the components of `y` it sees (sorted), among `wanted`.
    ///
    /// The nodes of `y` are asked nearest first (by coordinates): a component is seen at its
    /// first visible member, and visible members are usually near, so a seen component
    /// costs few questions. The answer is the same in any order; only unseen components
    /// cost every member.
    fn components_seen(
        &mut self,
        x: &Indexed,
        y: &Indexed,
        x_is_a: bool,
        wanted: impl Fn(u32) -> bool,
    ) -> Vec<Vec<u32>> {
        let wanted: Vec<bool> = (0..y.members.len() as u32).map(&wanted).collect();
        let wanted_count = wanted.iter().filter(|&&w| w).count();
        let mut order: Vec<(f64, u32)> = Vec::with_capacity(y.map.nodes.len());
        let mut seen = vec![false; y.members.len()];
        (0..x.map.nodes.len() as u32)
            .map(|n| {
                let q = &x.map.nodes[n as usize].q;
                order.clear();
                order.extend(
                    y.map
                        .nodes
                        .iter()
                        .enumerate()
                        .filter(|&(m, _node)| wanted[y.component[m] as usize])
                        .map(|(m, node)| {
                            let d: f64 =
                                q.iter().zip(&node.q).map(|(a, b)| (a - b) * (a - b)).sum();
                            (d, m as u32)
                        }),
                );
                order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                seen.iter_mut().for_each(|s| *s = false);
                let mut found = Vec::new();
                for &(_, m) in &order {
                    let c = y.component[m as usize];
                    if seen[c as usize] {
                        continue;
                    }
                    if self.sees(x, n, y, m, x_is_a) {
                        seen[c as usize] = true;
                        found.push(c);
                        if found.len() == wanted_count {
                            break;
                        }
                    }
                }
                found.sort_unstable();
                found
            })
            .collect()
    }
}

/// Most pairs a dense [`PairMemo`] holds: 2 bits each, 64 MiB.
const DENSE_MEMO_PAIRS: u64 = 1 << 28;

/// The answers asked between the nodes of `a` and those of `b`: two bits a pair (asked,
/// visible) in a table of |a| x |b| while that stays under [`DENSE_MEMO_PAIRS`], else a
/// hash map. Many small components make almost every pair a question; a hash map of
/// that many entries misses the cache on every one, the table only every few rows.
/// Both O(1) per pair.
enum PairMemo {
    Dense { columns: u64, bits: Vec<u64> },
    Sparse(HashMap<(u32, u32), bool>),
}

impl PairMemo {
    fn new(rows: usize, columns: usize) -> Self {
        let pairs = rows as u64 * columns as u64;
        if pairs <= DENSE_MEMO_PAIRS {
            Self::Dense {
                columns: columns as u64,
                bits: vec![0; (2 * pairs).div_ceil(64) as usize],
            }
        } else {
            Self::Sparse(HashMap::new())
        }
    }

    fn get(&self, (n, m): (u32, u32)) -> Option<bool> {
        match self {
            Self::Dense { columns, bits } => {
                let at = 2 * (n as u64 * columns + m as u64);
                let word = bits[(at / 64) as usize] >> (at % 64);
                (word & 1 == 1).then_some(word & 2 == 2)
            }
            Self::Sparse(map) => map.get(&(n, m)).copied(),
        }
    }

    fn insert(&mut self, (n, m): (u32, u32), visible: bool) {
        match self {
            Self::Dense { columns, bits } => {
                let at = 2 * (n as u64 * *columns + m as u64);
                bits[(at / 64) as usize] |= (1 | (visible as u64) << 1) << (at % 64);
            }
            Self::Sparse(map) => {
                map.insert((n, m), visible);
            }
        }
    }
}

fn intersects(a: &[u32], b: &[u32]) -> bool {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Equal => return true,
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
        }
    }
    false
}

fn fraction(count: u64, total: u64) -> f64 {
    if total == 0 {
        1.0
    } else {
        count as f64 / total as f64
    }
}

fn direction<V: Visibility>(
    x: &Indexed,
    y: &Indexed,
    x_is_a: bool,
    sightings: &mut Sightings<V>,
) -> Direction {
    let seen = sightings.components_seen(x, y, x_is_a, |_| true);
    let usable_seen: Vec<Vec<u32>> = seen
        .iter()
        .map(|s| {
            s.iter()
                .copied()
                .filter(|&c| y.usable[c as usize])
                .collect()
        })
        .collect();
    let n = x.map.nodes.len();
    let in_usable = |i: usize| x.usable[x.component[i] as usize];
    let revealing = (0..n)
        .filter(|&i| in_usable(i) && usable_seen[i].is_empty())
        .count() as u64;
    // Trapped: sees no usable component of x (its own, when usable, by itself) nor of y.
    let mut trapped = 0;
    for (i, seen_usable) in usable_seen.iter().enumerate().take(n) {
        if in_usable(i) || !seen_usable.is_empty() {
            continue;
        }
        let sees_usable_x = (0..x.members.len() as u32)
            .filter(|&c| x.usable[c as usize])
            .any(|c| {
                x.members[c as usize]
                    .iter()
                    .any(|&m| sightings.sees_within(x, x_is_a, i as u32, m))
            });
        if !sees_usable_x {
            trapped += 1;
        }
    }
    let mut spanning = 0;
    for (c, members) in x.members.iter().enumerate() {
        if !x.usable[c] {
            continue;
        }
        let mut reached: Vec<u32> = members
            .iter()
            .flat_map(|&m| usable_seen[m as usize].iter().copied())
            .collect();
        reached.sort_unstable();
        reached.dedup();
        if reached.len() >= 2 {
            spanning += 1;
        }
    }
    let node_similar = seen.iter().filter(|s| !s.is_empty()).count() as u64;
    let edges: Vec<(u32, u32)> = x
        .neighbours
        .iter()
        .enumerate()
        .flat_map(|(i, ns)| {
            ns.iter()
                .filter(move |&&j| (i as u32) < j)
                .map(move |&j| (i as u32, j))
        })
        .collect();
    let edge_similar = edges
        .iter()
        .filter(|(u, v)| intersects(&seen[*u as usize], &seen[*v as usize]))
        .count() as u64;
    let (mut pairs, mut path_similar) = (0u64, 0u64);
    for members in &x.members {
        for (k, &u) in members.iter().enumerate() {
            for &v in &members[k + 1..] {
                pairs += 1;
                if intersects(&usable_seen[u as usize], &usable_seen[v as usize]) {
                    path_similar += 1;
                }
            }
        }
    }
    Direction {
        revealing,
        trapped,
        spanning,
        efficiency_ratio: (y.figures.efficiency != 0.0)
            .then(|| x.figures.efficiency / y.figures.efficiency),
        node_similarity: fraction(node_similar, n as u64),
        edge_similarity: fraction(edge_similar, edges.len() as u64),
        path_similarity: fraction(path_similar, pairs),
    }
}

impl<V: Visibility> Sightings<'_, V> {
    /// Whether nodes `n` and `m` of the same map see each other: itself, an edge, or the
    /// local planner (asked at most once per pair).
    fn sees_within(&mut self, x: &Indexed, x_is_a: bool, n: u32, m: u32) -> bool {
        if n == m || x.neighbours[n as usize].contains(&m) {
            return true;
        }
        let key = (n.min(m), n.max(m));
        let memo = &mut self.within[usize::from(!x_is_a)];
        if let Some(&answer) = memo.get(&key) {
            return answer;
        }
        self.calls += 1;
        let answer = self
            .visibility
            .visible_inside(&x.map.nodes[n as usize].q, &x.map.nodes[m as usize].q);
        memo.insert(key, answer);
        answer
    }
}

/// Compares roadmaps `a` and `b` over the space of `visibility`, with `witnesses` for
/// each one's coverage and connectivity, usable fraction `x` and `basis`.
///
/// A node of `a` and a node of `b` are the same node when they have the same id and the
/// same configuration; the same node sees itself, and an edge of either map between
/// shared nodes proves visibility. Every other pair is asked of the local planner at most
/// once. Cost: O(|a| |b|) visibility queries at worst (less with early exits).
///
/// # Errors
///
/// [`CompareError`] naming the map and item: a bad node or edge (as the monitor refuses
/// them), or a bad witness.
///
/// ```
/// use roadmap_monitor::compare::compare;
/// use roadmap_monitor::io::parse_roadmap;
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace};
/// use roadmap_monitor::UsableBasis;
///
/// // A wall with no door: a has nodes on both sides, b only on the left.
/// let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![AlignedBox::new(vec![0.45, 0.0], vec![0.55, 1.0])])?;
/// let a = parse_roadmap("a", r#"{"nodes": [{"id": 0, "q": [0.1, 0.5]}, {"id": 1, "q": [0.9, 0.5]}]}"#)?;
/// let b = parse_roadmap("b", r#"{"nodes": [{"id": 5, "q": [0.2, 0.2]}]}"#)?;
/// let c = compare(&space, &a, &b, &[], 0.01, UsableBasis::Largest)?;
/// assert_eq!(c.a_to_b.revealing, 1); // node 1 is seen by nothing of b
/// assert_eq!(c.a_to_b.node_similarity, 0.5);
/// assert!(!c.similar);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn compare<V: Visibility>(
    visibility: &V,
    a: &Roadmap,
    b: &Roadmap,
    witnesses: &[Vec<f64>],
    x: f64,
    basis: UsableBasis,
) -> Result<Comparison, CompareError> {
    let dimension = a
        .nodes
        .first()
        .or(b.nodes.first())
        .map(|n| n.q.len())
        .or(visibility.dimension())
        .unwrap_or(1);
    let config = MonitorConfig::builder(dimension.max(1))
        .usable_fraction(x)
        .usable_basis(basis)
        .witnesses(witnesses.to_vec())
        .build()
        .map_err(|e| match e {
            BuildError::Witness { index, error } => CompareError {
                map: "witnesses",
                field: format!("witnesses[{index}]"),
                message: error.to_string(),
            },
            other => CompareError {
                map: "a",
                field: String::new(),
                message: other.to_string(),
            },
        })?;
    let (ia, calls_a) = index("a", a, visibility, &config)?;
    let (ib, calls_b) = index("b", b, visibility, &config)?;
    let mut sightings = Sightings {
        visibility,
        calls: 0,
        between: PairMemo::new(a.nodes.len(), b.nodes.len()),
        within: [HashMap::new(), HashMap::new()],
    };
    let a_to_b = direction(&ia, &ib, true, &mut sightings);
    let b_to_a = direction(&ib, &ia, false, &mut sightings);
    let similar = a_to_b.node_similarity == 1.0
        && a_to_b.path_similarity == 1.0
        && b_to_a.node_similarity == 1.0
        && b_to_a.path_similarity == 1.0;
    Ok(Comparison {
        a_to_b,
        b_to_a,
        similar,
        a: ia.figures,
        b: ib.figures,
        oracle_calls: calls_a + calls_b + sightings.calls,
    })
}
