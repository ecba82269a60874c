//! The fill-reducing ordering of the unknowns.

/// A minimum-degree ordering of the graph of the symmetric pattern `pattern(i, j)`
/// (order `n`): repeatedly eliminates the node with the fewest remaining neighbours (the
/// lowest index among equals) and joins its neighbours, as the fill of Gaussian
/// elimination does.
pub(crate) fn minimum_degree_order(n: usize, pattern: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    let words = n.div_ceil(64);
    let mut adjacent = vec![0u64; n * words];
    for i in 0..n {
        for j in i + 1..n {
            if pattern(i, j) || pattern(j, i) {
                adjacent[i * words + j / 64] |= 1 << (j % 64);
                adjacent[j * words + i / 64] |= 1 << (i % 64);
            }
        }
    }
    let mut remaining = vec![0u64; words];
    for j in 0..n {
        remaining[j / 64] |= 1 << (j % 64);
    }
    let degree_of = |adjacent: &[u64], remaining: &[u64], i: usize| -> u32 {
        adjacent[i * words..(i + 1) * words].iter().zip(remaining).map(|(a, r)| (a & r).count_ones()).sum()
    };
    // The remaining nodes' degrees, kept as the graph changes: eliminating a node
    // changes the degrees of its neighbours only.
    // An eliminated node's degree is u32::MAX, above every remaining one's.
    let mut degree: Vec<u32> = (0..n).map(|i| degree_of(&adjacent, &remaining, i)).collect();
    let mut order = Vec::with_capacity(n);
    let mut neighbours = vec![0u64; words];
    for _ in 0..n {
        // The first node of the least degree.
        let (mut pick, mut least) = (0, u32::MAX);
        for (i, &d) in degree.iter().enumerate() {
            if d < least {
                (pick, least) = (i, d);
            }
        }
        degree[pick] = u32::MAX;
        remaining[pick / 64] &= !(1 << (pick % 64));
        for (w, neighbour) in neighbours.iter_mut().enumerate() {
            *neighbour = adjacent[pick * words + w] & remaining[w];
        }
        for i in 0..n {
            if neighbours[i / 64] & (1 << (i % 64)) != 0 {
                for w in 0..words {
                    adjacent[i * words + w] |= neighbours[w];
                }
                adjacent[i * words + i / 64] &= !(1 << (i % 64));
                degree[i] = degree_of(&adjacent, &remaining, i);
            }
        }
        order.push(pick);
    }
    order
}
