//! The 4-connected pieces of a grid: the one flood the click tool's stray pieces, the
//! scripted annotator's error regions and the planner's ground grid share.

/// The 4-connected pieces of equal nonzero value in `values` (row-major, `width` wide),
/// each as its indices in ascending order, the pieces in the order of their first index.
pub fn pieces(values: &[u8], width: usize) -> Vec<Vec<usize>> {
    if width == 0 {
        return Vec::new();
    }
    let height = values.len() / width;
    let n = width * height;
    let mut seen = vec![false; n];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        let kind = values[start];
        if kind == 0 || seen[start] {
            continue;
        }
        let mut piece = Vec::new();
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            piece.push(i);
            let (x, y) = (i % width, i / width);
            let mut visit = |j: usize| {
                if !seen[j] && values[j] == kind {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < width {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - width);
            }
            if y + 1 < height {
                visit(i + width);
            }
        }
        piece.sort_unstable();
        out.push(piece);
    }
    out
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
