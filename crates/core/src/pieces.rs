//! The 4-connected pieces of a grid: the one flood the click tool's stray pieces, the
//! scripted annotator's error regions and the planner's ground grid share; and the
//! 4-neighbourhood itself, which SLIC's connectivity pass and the click tool's pixel band
//! read too.

/// The 4-connected pieces of equal nonzero value in `values` (row-major, `width` wide),
/// each as its indices in ascending order, the pieces in the order of their first index.
pub fn pieces(values: &[u8], width: usize) -> Vec<Vec<usize>> {
    if width == 0 {
        return Vec::new();
    }
    let n = values.len() / width * width;
    // Label by flood, then gather each label's indices in one scan: ascending without a
    // sort (a region of a few hundred thousand pixels sorted cost more than the flood).
    let (label, sizes) = labels(&values[..n], width);
    let mut out: Vec<Vec<usize>> = sizes.iter().map(|&s| Vec::with_capacity(s)).collect();
    for (i, &l) in label.iter().enumerate() {
        if l != NO_PIECE {
            out[l as usize].push(i);
        }
    }
    out
}

/// The 4-neighbours of index `p` in a grid `width` x `height` (row-major): left, right,
/// up, down, None past an edge.
pub fn neighbours(p: usize, width: usize, height: usize) -> [Option<usize>; 4] {
    let (x, y) = (p % width, p / width);
    [
        (x > 0).then(|| p - 1),
        (x + 1 < width).then(|| p + 1),
        (y > 0).then(|| p - width),
        (y + 1 < height).then(|| p + width),
    ]
}

/// No piece (a zero value) in [`labels`].
pub const NO_PIECE: u32 = u32::MAX;

/// The pieces of [`pieces`] as a label per index: its piece (numbered in the order of their first index; `NO_PIECE` for a
/// zero), and each piece's size.
pub fn labels(values: &[u8], width: usize) -> (Vec<u32>, Vec<usize>) {
    let n = values.len();
    let height = n / width;
    let mut label = vec![NO_PIECE; n];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        let kind = values[start];
        if kind == 0 || label[start] != NO_PIECE {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0;
        label[start] = id;
        stack.push(start);
        while let Some(i) = stack.pop() {
            size += 1;
            for j in neighbours(i, width, height).into_iter().flatten() {
                if label[j] == NO_PIECE && values[j] == kind {
                    label[j] = id;
                    stack.push(j);
                }
            }
        }
        sizes.push(size);
    }
    (label, sizes)
}

#[cfg(test)]
mod tests {
    use super::pieces;

    /// Pieces are 4-connected (a diagonal touch is two pieces) and of one value (two
    /// values side by side are two pieces); zero is no piece.
    #[test]
    fn pieces_are_four_connected_and_of_one_value() {
        #[rustfmt::skip]
        let grid = [
            1, 1, 0, 2,
            0, 0, 1, 2,
            1, 0, 1, 1,
        ];
        assert_eq!(
            pieces(&grid, 4),
            vec![vec![0, 1], vec![3, 7], vec![6, 10, 11], vec![8]]
        );
        assert!(pieces(&[0, 0, 0], 3).is_empty());
        assert!(pieces(&[1, 1], 0).is_empty());
    }
}
