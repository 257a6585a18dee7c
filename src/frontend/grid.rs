//! The detection grid (seed III.C.1): the image is cut into square cells (200 px by default) and each
//! cell gets an equal share of the feature budget, so that features spread over the whole image; a
//! share a cell cannot fill (sky, a blank wall) goes to the cells that found more.
use crate::vision::ops::CellRequest;
use crate::vision::Vec2;

#[derive(Clone, Debug)]
pub struct Grid {
    pub cols: usize,
    pub rows: usize,
    cell: usize,
    width: usize,
    height: usize,
}

impl Grid {
    pub fn new(width: usize, height: usize, cell: usize) -> Self {
        let cell = cell.max(16);
        Self { cols: width.div_ceil(cell), rows: height.div_ceil(cell), cell, width, height }
    }

    pub fn cells(&self) -> usize {
        self.cols * self.rows
    }

    pub fn cell_of(&self, p: &Vec2) -> Option<usize> {
        if !(p.x >= 0.0 && p.y >= 0.0) {
            return None;
        }
        let (c, r) = (p.x as usize / self.cell, p.y as usize / self.cell);
        (c < self.cols && r < self.rows).then_some(r * self.cols + c)
    }

    /// Features per cell that a full image would have.
    pub fn share(&self, max_features: usize) -> usize {
        max_features.div_ceil(self.cells().max(1))
    }

    /// Requests for the cells below their share, asking each for twice what it lacks so that the
    /// surplus can fill the shares of cells without corners (see `select`).
    pub fn requests(&self, existing: &[Vec2], max_features: usize) -> Vec<(usize, CellRequest, usize)> {
        let share = self.share(max_features);
        let mut count = vec![0usize; self.cells()];
        for p in existing {
            if let Some(i) = self.cell_of(p) {
                count[i] += 1;
            }
        }
        let mut out = Vec::new();
        for (i, &have) in count.iter().enumerate() {
            let (c, r) = (i % self.cols, i / self.cols);
            let (x, y) = (c * self.cell, r * self.cell);
            let (w, h) = (self.cell.min(self.width - x), self.cell.min(self.height - y));
            // A clipped edge cell gets the share of its area: a thin strip along the border would
            // otherwise crowd features where they leave the image first.
            let own = ((share * w * h) as f64 / (self.cell * self.cell) as f64).round() as usize;
            let lack = own.saturating_sub(have);
            if lack == 0 {
                continue;
            }
            let req = CellRequest { x, y, w, h, count: 2 * lack };
            out.push((i, req, lack));
        }
        out
    }
}

/// Takes each cell's own share first, then fills the remaining budget round-robin from the surplus.
pub fn select(found: &[Vec<Vec2>], lacks: &[usize], budget: usize) -> Vec<Vec2> {
    let mut out = Vec::new();
    for (f, &lack) in found.iter().zip(lacks) {
        out.extend(f.iter().take(lack).copied());
    }
    out.truncate(budget);
    let mut k = 0;
    while out.len() < budget {
        let mut any = false;
        for (f, &lack) in found.iter().zip(lacks) {
            if let Some(p) = f.get(lack + k) {
                if out.len() < budget {
                    out.push(*p);
                    any = true;
                }
            }
        }
        if !any {
            break;
        }
        k += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_cover_the_image_and_shares_fill_the_budget() {
        let g = Grid::new(1280, 1024, 200);
        assert_eq!((g.cols, g.rows), (7, 6));
        let reqs = g.requests(&[], 120);
        // The bottom row is a 24 px strip: a share of 3 scaled by 24/200 rounds to none.
        assert_eq!(reqs.len(), 35);
        // Edge cells are clipped to the image.
        let last = reqs.last().unwrap().1;
        assert_eq!((last.x + last.w, last.y + last.h), (1280, 1000));
        // A cell holding its share asks for nothing.
        let full: Vec<Vec2> = (0..3).map(|k| Vec2::new(10.0 + k as f64, 10.0)).collect();
        assert_eq!(g.requests(&full, 120).len(), 34);
        // Empty cells' shares go to cells with surplus.
        let found = vec![vec![], vec![Vec2::new(1.0, 1.0), Vec2::new(2.0, 2.0), Vec2::new(3.0, 3.0), Vec2::new(4.0, 4.0)]];
        assert_eq!(select(&found, &[2, 2], 4).len(), 4);
        assert_eq!(select(&found, &[2, 2], 3).len(), 3);
    }
}
