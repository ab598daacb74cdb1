//! How far a basic PRM (uniform sampling, k nearest neighbours, the scene's default local
//! planner) gets in a built-in scene: `cargo run --release --example prm_probe -- hook 3000`
//! prints the components' sizes and whether start and goal are connected.

use roadmap_monitor::Visibility;
use roadmap_monitor::scene;
use roadmap_monitor::space::StateSpace;

fn find(p: &mut [usize], mut x: usize) -> usize {
    while p[x] != x {
        p[x] = p[p[x]];
        x = p[x];
    }
    x
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("hook");
    let n: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(3000);
    let k = 10;
    let s = scene::builtin(name).expect("a built-in robot scene");
    let space = s.space();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let mut nodes = vec![s.start().unwrap().to_vec(), s.goal().unwrap().to_vec()];
    let mut q = vec![0.0; space.state_dimension()];
    while nodes.len() < n + 2 {
        space.sample_uniform(&mut rng, &mut q);
        if space.is_valid(&q) {
            nodes.push(q.clone());
        }
    }
    let mut parent: Vec<usize> = (0..nodes.len()).collect();
    let mut edges = 0;
    for i in 0..nodes.len() {
        let mut near: Vec<(f64, usize)> = (0..nodes.len())
            .filter(|&j| j != i)
            .map(|j| (space.distance(&nodes[i], &nodes[j]), j))
            .collect();
        near.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        for &(_, j) in near.iter().take(k) {
            if find(&mut parent, i) != find(&mut parent, j) && space.visible(&nodes[i], &nodes[j]) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                parent[a] = b;
                edges += 1;
            }
        }
    }
    let mut sizes = std::collections::HashMap::new();
    for i in 0..nodes.len() {
        *sizes.entry(find(&mut parent, i)).or_insert(0usize) += 1;
    }
    let mut sizes: Vec<usize> = sizes.into_values().collect();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    let connected = find(&mut parent, 0) == find(&mut parent, 1);
    println!(
        "{name}: {} nodes, {edges} tree edges, {} components, largest {:?}, start-goal connected: {connected}, {:?}",
        nodes.len(),
        sizes.len(),
        &sizes[..sizes.len().min(6)],
        space.counts()
    );
}
