//! Terrain: a smooth ground surface (tilted plane, ramps, bumps, heightfields) with vertical step edges, plus solid
//! boxes (obstacles, HC tiles) and pebbles. Contact spheres query it for their deepest penetration.
//!
//! Everything is exact geometry except the smooth surface, which is treated as its tangent plane under the sphere
//! (fine while the surface curves gently on the scale of a toe). Steps, boxes and pebbles have true edges and
//! faces, so a toe running into one meets a near-horizontal normal: that is what the toe switch senses.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::KeyError;

/// Contact-spring parameters of a ground material (Hunt–Crossley normal, spring–damper tangential with a Coulomb
/// cone).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Normal stiffness k, N/m.
    pub stiffness: f64,
    /// Hunt–Crossley damping λ, s/m: F_n = k δ (1 + λ δ̇), so damping vanishes with the penetration δ.
    pub damping: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Tangential stick-spring stiffness, N/m.
    pub tangential_stiffness: f64,
    /// Tangential damping, N s/m.
    pub tangential_damping: f64,
    /// Penetration beyond which the contact model no longer holds and the run stops, m.
    pub max_penetration: f64,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            stiffness: 2.0e4,
            damping: 10.0,
            friction: 0.8,
            tangential_stiffness: 2.0e4,
            tangential_damping: 40.0,
            max_penetration: 0.02,
        }
    }
}

/// The tilt of the whole ground plane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ground {
    /// Height at the origin, m.
    pub height: f64,
    /// Uphill along +x, degrees.
    pub pitch_deg: f64,
    /// Right side (−y) down, degrees.
    pub roll_deg: f64,
}

/// One terrain feature, as written in a scenario file (`kind = "step"`, …). Positions in m along the world axes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Feature {
    /// The surface rises (or falls, for negative `height`) by `height` at x = `at`, with a vertical face.
    Step { at: f64, height: f64 },
    /// A ramp along x from `start` (to `end`, then level): uphill for positive `pitch_deg`.
    Slope {
        start: f64,
        #[serde(default)]
        end: Option<f64>,
        pitch_deg: f64,
    },
    /// A smooth bump across the whole width: raised cosine of `height` over `length` centred at x = `at`.
    Bump { at: f64, height: f64, length: f64 },
    /// A solid axis-aligned box (an obstacle): centre and full size, m.
    Box { center: [f64; 3], size: [f64; 3] },
    /// Half-buried spheres scattered over a region, `density` per m², diameters in [`min_size`, `max_size`].
    Pebbles {
        x: [f64; 2],
        y: [f64; 2],
        density: f64,
        min_size: f64,
        max_size: f64,
        seed: u64,
    },
    /// HC terrain: square horizontal tiles of side `cell` at random heights in [0, `max_height`].
    Hc {
        x: [f64; 2],
        y: [f64; 2],
        cell: f64,
        max_height: f64,
        seed: u64,
    },
    /// A bilinear heightfield added to the surface: `heights[row * cols + col]` at `origin + (col, row) * spacing`.
    Heightfield {
        origin: [f64; 2],
        spacing: f64,
        rows: usize,
        cols: usize,
        heights: Vec<f64>,
    },
}

/// The terrain as written in a scenario file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainSpec {
    pub material: Material,
    pub ground: Ground,
    #[serde(rename = "feature")]
    pub features: Vec<Feature>,
}

/// Where a sphere meets the terrain.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Touch {
    /// Penetration depth along `normal`, m (positive = overlapping).
    pub depth: f64,
    /// Unit surface normal, out of the terrain.
    pub normal: Vector3<f64>,
}

#[derive(Clone, Debug, PartialEq)]
struct Solid {
    min: Vector3<f64>,
    max: Vector3<f64>,
}

impl Solid {
    /// Whether `point` is inside or on the solid, within `margin`.
    fn holds(&self, point: &Vector3<f64>, margin: f64) -> bool {
        (0..3).all(|i| self.min[i] - margin <= point[i] && point[i] <= self.max[i] + margin)
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Pebble {
    center: Vector3<f64>,
    radius: f64,
}

/// A uniform grid over a rectangle, for finding the pebbles or tiles near a point: each item is filed under the
/// cell of its centre.
#[derive(Clone, Debug, PartialEq)]
struct Buckets {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    /// How far an item reaches from its centre along x or y: the largest pebble's radius, a tile's half side.
    extent: f64,
    items: Vec<Vec<u32>>,
}

/// At most this many grid cells, and pebbles, in one pebble field: a few hundred MB at most.
const MAX_GRID_CELLS: f64 = 1e7;
const MAX_PEBBLES: f64 = 1e6;

impl Buckets {
    fn new(x: [f64; 2], y: [f64; 2], cell: f64, extent: f64) -> Buckets {
        let nx = (((x[1] - x[0]) / cell).ceil() as usize).max(1);
        let ny = (((y[1] - y[0]) / cell).ceil() as usize).max(1);
        Buckets {
            x0: x[0],
            y0: y[0],
            cell,
            nx,
            ny,
            extent,
            items: vec![Vec::new(); nx * ny],
        }
    }

    fn cell_of(&self, x: f64, y: f64) -> (i64, i64) {
        (
            ((x - self.x0) / self.cell).floor() as i64,
            ((y - self.y0) / self.cell).floor() as i64,
        )
    }

    fn insert(&mut self, x: f64, y: f64, id: u32) {
        let (i, j) = self.cell_of(x, y);
        if i >= 0 && j >= 0 && (i as usize) < self.nx && (j as usize) < self.ny {
            self.items[j as usize * self.nx + i as usize].push(id);
        }
    }

    /// Every item that may touch a sphere of `radius` centred over (x, y): those whose centre is within
    /// `radius` + `extent` along x and y, filed in the ⌈reach / cell⌉ rings of cells around the sphere's (a fixed
    /// 3×3 reached one cell only, and a sphere wider than the pebbles missed the far ones until one appeared in a
    /// single step, deep).
    fn near(&self, x: f64, y: f64, radius: f64) -> impl Iterator<Item = u32> + '_ {
        let reach = radius + self.extent;
        let rings = ((reach / self.cell).ceil() as i64).max(1);
        let (ci, cj) = self.cell_of(x, y);
        // Only the cells of the grid: a sphere far outside gets an empty range, however large its reach.
        let span = |c: i64, n: usize| {
            let lo = c.saturating_sub(rings).max(0);
            let hi = c.saturating_add(rings).min(n as i64 - 1);
            lo..hi + 1
        };
        let (is, js) = (span(ci, self.nx), span(cj, self.ny));
        js.flat_map(move |j| is.clone().map(move |i| (i as usize, j as usize)))
            .flat_map(move |(i, j)| self.items[j * self.nx + i].iter().copied())
    }
}

/// Terrain ready for queries.
#[derive(Clone, Debug, PartialEq)]
pub struct Terrain {
    pub spec: TerrainSpec,
    /// Step edges sorted by x: (x, height change).
    steps: Vec<(f64, f64)>,
    /// Box obstacles, checked one by one (a scenario has few).
    boxes: Vec<Solid>,
    /// HC tiles, found through their buckets.
    tiles: Vec<Solid>,
    pebbles: Vec<Pebble>,
    pebble_buckets: Vec<Buckets>,
    /// Per HC feature: the index of its first tile and the grid over its tiles.
    tile_buckets: Vec<(usize, Buckets)>,
}

impl Material {
    fn check(&self) -> Result<(), KeyError> {
        for (key, v) in [
            ("material.stiffness", self.stiffness),
            ("material.tangential_stiffness", self.tangential_stiffness),
            ("material.max_penetration", self.max_penetration),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(KeyError::new(key, format!("must be > 0, got {v}")));
            }
        }
        for (key, v) in [
            ("material.damping", self.damping),
            ("material.friction", self.friction),
            ("material.tangential_damping", self.tangential_damping),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(KeyError::new(key, format!("must be ≥ 0, got {v}")));
            }
        }
        Ok(())
    }
}

impl Ground {
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0)` on purpose: it also rejects NaN.
    fn check(&self) -> Result<(), KeyError> {
        // A NaN height would only show as a "trunk position: not finite" divergence one step in.
        if !self.height.is_finite() {
            return Err(KeyError::new(
                "ground.height",
                format!("must be finite, got {}", self.height),
            ));
        }
        for (key, v) in [
            ("ground.pitch_deg", self.pitch_deg),
            ("ground.roll_deg", self.roll_deg),
        ] {
            if !(v.abs() < 60.0) {
                return Err(KeyError::new(key, format!("must be within ±60°, got {v}")));
            }
        }
        Ok(())
    }
}

impl Feature {
    /// The feature's fields checked; the error's key names it as `terrain.feature[k]`.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0)` on purpose: it also rejects NaN.
    fn check(&self, k: usize) -> Result<(), KeyError> {
        let key = |field: &str| format!("terrain.feature[{k}].{field}");
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(KeyError::new(
                    key(field),
                    format!("must be finite, got {v}"),
                ))
            }
        };
        let region = |x: [f64; 2], y: [f64; 2]| {
            if !(x[0] < x[1]) || !(y[0] < y[1]) {
                return Err(KeyError::new(
                    key("x"),
                    "the region needs x[0] < x[1] and y[0] < y[1]".to_string(),
                ));
            }
            if (x[1] - x[0]) * (y[1] - y[0]) > 1e4 {
                return Err(KeyError::new(
                    key("x"),
                    "the region is larger than 10 000 m²",
                ));
            }
            Ok(())
        };
        match self {
            Feature::Step { at, height } => {
                finite("at", *at)?;
                finite("height", *height)?;
            }
            Feature::Slope {
                start,
                end,
                pitch_deg,
            } => {
                finite("start", *start)?;
                if !(pitch_deg.abs() < 60.0) {
                    return Err(KeyError::new(
                        key("pitch_deg"),
                        format!("must be within ±60°, got {pitch_deg}"),
                    ));
                }
                if let Some(e) = end
                    && !(*e > *start && e.is_finite())
                {
                    return Err(KeyError::new(
                        key("end"),
                        format!(
                            "must be finite and after start ({start}), got {e} (no end: leave it out)"
                        ),
                    ));
                }
            }
            Feature::Bump { at, height, length } => {
                finite("at", *at)?;
                finite("height", *height)?;
                if !(*length > 0.0 && length.is_finite()) {
                    return Err(KeyError::new(
                        key("length"),
                        format!("must be finite and > 0, got {length}"),
                    ));
                }
            }
            Feature::Box { center, size } => {
                if size.iter().any(|s| !(*s > 0.0 && s.is_finite())) {
                    return Err(KeyError::new(
                        key("size"),
                        format!("every side must be > 0, got {size:?}"),
                    ));
                }
                if center.iter().any(|c| !c.is_finite()) {
                    return Err(KeyError::new(key("center"), "must be finite"));
                }
            }
            Feature::Pebbles {
                x,
                y,
                density,
                min_size,
                max_size,
                ..
            } => {
                region(*x, *y)?;
                if !(*min_size > 0.0 && min_size <= max_size && *max_size < 0.5) {
                    return Err(KeyError::new(
                        key("max_size"),
                        format!("need 0 < min_size ≤ max_size < 0.5 m, got {min_size}..{max_size}"),
                    ));
                }
                if !(*density >= 0.0 && *density <= 1e4) {
                    return Err(KeyError::new(
                        key("density"),
                        format!("must be in [0, 10000] per m², got {density}"),
                    ));
                }
                // The pebbles are found through a grid of max_size cells, and each is kept: both must fit in memory
                // (a tiny max_size over a large region asked for hundreds of GB and aborted the process).
                let area = (x[1] - x[0]) * (y[1] - y[0]);
                if area / (max_size * max_size) > MAX_GRID_CELLS {
                    return Err(KeyError::new(
                        key("max_size"),
                        format!(
                            "over {area} m² the pebble grid of {max_size} m cells has more than {MAX_GRID_CELLS:e} \
                             cells: max_size must be at least {:.4} m here",
                            (area / MAX_GRID_CELLS).sqrt()
                        ),
                    ));
                }
                if density * area > MAX_PEBBLES {
                    return Err(KeyError::new(
                        key("density"),
                        format!(
                            "{density} per m² over {area} m² is more than {MAX_PEBBLES:e} pebbles"
                        ),
                    ));
                }
            }
            Feature::Hc {
                x,
                y,
                cell,
                max_height,
                ..
            } => {
                region(*x, *y)?;
                if !(*cell >= 0.02 && cell.is_finite()) {
                    return Err(KeyError::new(
                        key("cell"),
                        format!("must be finite and ≥ 0.02 m, got {cell}"),
                    ));
                }
                // The tiles fill the region exactly: a region that is no whole number of cells would be covered
                // past its stated end, where `feature_at` no longer names the HC terrain.
                for (axis, [lo, hi]) in [("x", *x), ("y", *y)] {
                    let n = (hi - lo) / cell;
                    if (n - n.round()).abs() > 1e-6 * n.max(1.0) {
                        return Err(KeyError::new(
                            key(axis),
                            format!(
                                "{lo}..{hi} is {n} cells of {cell} m: it must be a whole number"
                            ),
                        ));
                    }
                }
                if !(*max_height >= 0.0 && *max_height < 1.0) {
                    return Err(KeyError::new(
                        key("max_height"),
                        format!("must be in [0, 1) m, got {max_height}"),
                    ));
                }
            }
            Feature::Heightfield {
                origin,
                spacing,
                rows,
                cols,
                heights,
            } => {
                for (field, n) in [("rows", *rows), ("cols", *cols)] {
                    if !(2..=MAX_HEIGHTFIELD_SIDE).contains(&n) {
                        return Err(KeyError::new(
                            key(field),
                            format!("must be in [2, {MAX_HEIGHTFIELD_SIDE}], got {n}"),
                        ));
                    }
                }
                // Both sides are capped, so the product cannot overflow; checked all the same.
                let count = rows.checked_mul(*cols);
                if count != Some(heights.len()) {
                    return Err(KeyError::new(
                        key("heights"),
                        format!(
                            "need rows × cols = {rows} × {cols} = {} values, got {}",
                            count.map_or("too many".to_string(), |c| c.to_string()),
                            heights.len()
                        ),
                    ));
                }
                if !(*spacing > 0.0 && spacing.is_finite()) {
                    return Err(KeyError::new(
                        key("spacing"),
                        format!("must be > 0 and finite, got {spacing}"),
                    ));
                }
                if origin.iter().any(|o| !o.is_finite()) {
                    return Err(KeyError::new(
                        key("origin"),
                        format!("must be finite, got {origin:?}"),
                    ));
                }
                if let Some(k) = heights.iter().position(|h| !h.is_finite()) {
                    return Err(KeyError::new(
                        key("heights"),
                        format!(
                            "must be finite, got {} at row {}, col {}",
                            heights[k],
                            k / cols,
                            k % cols
                        ),
                    ));
                }
                // The field is added to the surface inside its grid only: a border height other than 0 is a
                // vertical cliff, and the smooth surface has no side faces to meet a foot crossing it.
                let border = (0..heights.len()).find(|&k| {
                    let (r, c) = (k / cols, k % cols);
                    (r == 0 || r == rows - 1 || c == 0 || c == cols - 1) && heights[k] != 0.0
                });
                if let Some(k) = border {
                    let h = heights[k];
                    return Err(KeyError::new(
                        key("heights"),
                        format!(
                            "the border (first and last row and column) must be 0, got {h} at row {}, col {}: the \
                             field is added to the surface and has no side faces: a foot crossing this border \
                             would find itself {:.3} m deep",
                            k / cols,
                            k % cols,
                            h.abs()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The most rows or columns a heightfield may have: a 10 000 m² region (the pebbles' and tiles' cap) at 0.1 m
/// spacing, and far below where `rows × cols` could overflow.
pub const MAX_HEIGHTFIELD_SIDE: usize = 10_000;

impl Default for Terrain {
    fn default() -> Self {
        Terrain::new(TerrainSpec::default()).expect("flat ground is valid")
    }
}

/// The unit normal, out of the ground, of a surface of gradient (∂h/∂x, ∂h/∂y).
pub fn surface_normal(gradient: [f64; 2]) -> Vector3<f64> {
    Vector3::new(-gradient[0], -gradient[1], 1.0).normalize()
}

impl Terrain {
    /// Builds the terrain; the error names the offending field by its key.
    pub fn new(spec: TerrainSpec) -> Result<Terrain, KeyError> {
        spec.material.check()?;
        spec.ground.check()?;
        for (k, f) in spec.features.iter().enumerate() {
            f.check(k)?;
        }
        let mut terrain = Terrain {
            spec: spec.clone(),
            steps: Vec::new(),
            boxes: Vec::new(),
            tiles: Vec::new(),
            pebbles: Vec::new(),
            pebble_buckets: Vec::new(),
            tile_buckets: Vec::new(),
        };
        for f in &spec.features {
            terrain.add(f);
        }
        terrain.steps.sort_by(|a, b| a.0.total_cmp(&b.0));
        terrain.rest_on_surface();
        Ok(terrain)
    }

    /// A checked feature's solids and lookups; slopes, bumps and height fields are read from the spec directly.
    fn add(&mut self, f: &Feature) {
        match f {
            Feature::Step { at, height } => self.steps.push((*at, *height)),
            Feature::Box { center, size } => {
                let c = Vector3::from(*center);
                let half = Vector3::from(*size) / 2.0;
                self.boxes.push(Solid {
                    min: c - half,
                    max: c + half,
                });
            }
            Feature::Pebbles {
                x,
                y,
                density,
                min_size,
                max_size,
                seed,
            } => {
                let mut rng = ChaCha8Rng::seed_from_u64(*seed);
                let count = (density * (x[1] - x[0]) * (y[1] - y[0])).round() as usize;
                let mut buckets = Buckets::new(*x, *y, *max_size, max_size / 2.0);
                for _ in 0..count {
                    let (px, py) = (rng.random_range(x[0]..x[1]), rng.random_range(y[0]..y[1]));
                    let radius = 0.5 * rng.random_range(*min_size..=*max_size);
                    let id = self.pebbles.len() as u32;
                    buckets.insert(px, py, id);
                    self.pebbles.push(Pebble {
                        center: Vector3::new(px, py, 0.0),
                        radius,
                    });
                }
                self.pebble_buckets.push(buckets);
            }
            Feature::Hc {
                x,
                y,
                cell,
                max_height,
                seed,
            } => {
                let mut rng = ChaCha8Rng::seed_from_u64(*seed);
                let mut buckets = Buckets::new(*x, *y, *cell, cell / 2.0);
                let first = self.tiles.len();
                for j in 0..buckets.ny {
                    for i in 0..buckets.nx {
                        let (x0, y0) = (x[0] + i as f64 * cell, y[0] + j as f64 * cell);
                        let top = rng.random_range(0.0..=*max_height);
                        buckets.insert(
                            x0 + cell / 2.0,
                            y0 + cell / 2.0,
                            (self.tiles.len() - first) as u32,
                        );
                        // Tiles sit on the local surface: placed once the whole surface is known.
                        self.tiles.push(Solid {
                            min: Vector3::new(x0, y0, f64::NAN),
                            max: Vector3::new(x0 + cell, y0 + cell, top),
                        });
                    }
                }
                self.tile_buckets.push((first, buckets));
            }
            Feature::Slope { .. } | Feature::Bump { .. } | Feature::Heightfield { .. } => {}
        }
    }

    /// Pebbles and tiles rest on the smooth surface under them, once the whole surface is known.
    fn rest_on_surface(&mut self) {
        for p in 0..self.pebbles.len() {
            let c = self.pebbles[p].center;
            self.pebbles[p].center.z = self.surface(c.x, c.y).0;
        }
        for s in 0..self.tiles.len() {
            let (min, max) = (self.tiles[s].min, self.tiles[s].max);
            let base = self.surface((min.x + max.x) / 2.0, (min.y + max.y) / 2.0).0;
            // A tile's `max.z` held its height above the surface until now.
            self.tiles[s].min.z = base - 1.0;
            self.tiles[s].max.z = base + max.z;
        }
    }

    /// The smooth surface: height and gradient (∂h/∂x, ∂h/∂y) at (x, y), steps included as offsets
    /// ([`surface_normal`] of the gradient is its normal).
    pub fn surface(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let g = &self.spec.ground;
        let (tp, tr) = (
            g.pitch_deg.to_radians().tan(),
            g.roll_deg.to_radians().tan(),
        );
        let mut h = g.height + tp * x + tr * y;
        let mut grad = [tp, tr];
        for f in &self.spec.features {
            match f {
                Feature::Slope {
                    start,
                    end,
                    pitch_deg,
                } => {
                    let t = pitch_deg.to_radians().tan();
                    let stop = end.unwrap_or(f64::INFINITY);
                    if x > *start {
                        h += t * (x.min(stop) - start);
                        if x < stop {
                            grad[0] += t;
                        }
                    }
                }
                Feature::Bump { at, height, length } => {
                    let u = (x - at) / length;
                    if u.abs() < 0.5 {
                        let phase = 2.0 * std::f64::consts::PI * u;
                        h += height * 0.5 * (1.0 + phase.cos());
                        grad[0] -= height * 0.5 * phase.sin() * 2.0 * std::f64::consts::PI / length;
                    }
                }
                Feature::Heightfield {
                    origin,
                    spacing,
                    rows,
                    cols,
                    heights,
                } => {
                    let (u, v) = ((x - origin[0]) / spacing, (y - origin[1]) / spacing);
                    if u >= 0.0 && v >= 0.0 && u < (*cols - 1) as f64 && v < (*rows - 1) as f64 {
                        let (i, j) = (u.floor() as usize, v.floor() as usize);
                        let (fu, fv) = (u - i as f64, v - j as f64);
                        let at = |r: usize, c: usize| heights[r * cols + c];
                        let (h00, h10, h01, h11) =
                            (at(j, i), at(j, i + 1), at(j + 1, i), at(j + 1, i + 1));
                        h += h00 * (1.0 - fu) * (1.0 - fv)
                            + h10 * fu * (1.0 - fv)
                            + h01 * (1.0 - fu) * fv
                            + h11 * fu * fv;
                        grad[0] += ((h10 - h00) * (1.0 - fv) + (h11 - h01) * fv) / spacing;
                        grad[1] += ((h01 - h00) * (1.0 - fu) + (h11 - h10) * fu) / spacing;
                    }
                }
                _ => {}
            }
        }
        for (at, dh) in &self.steps {
            if x >= *at {
                h += dh;
            }
        }
        (h, grad)
    }

    /// The highest solid point at (x, y): smooth surface, boxes, tiles and pebbles.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let mut h = self.surface(x, y).0;
        for s in self.boxes.iter().chain(&self.tiles) {
            if x >= s.min.x && x <= s.max.x && y >= s.min.y && y <= s.max.y {
                h = h.max(s.max.z);
            }
        }
        for p in &self.pebbles {
            let d2 = (x - p.center.x).powi(2) + (y - p.center.y).powi(2);
            if d2 < p.radius * p.radius {
                h = h.max(p.center.z + (p.radius * p.radius - d2).sqrt());
            }
        }
        h
    }

    /// The deepest overlap of a sphere with the terrain, if any, for a sphere with no contact history (a solid
    /// whose inside holds the centre is left through its nearest face).
    pub fn touch(&self, center: &Vector3<f64>, radius: f64) -> Option<Touch> {
        self.touch_from(center, radius, None).0
    }

    /// The overlap of a sphere with the terrain, and the face to keep for its next query. `entry` is the face
    /// by which the sphere's centre entered a solid (or would, while it is still outside): a centre inside a box
    /// is pushed back out through that face, not through whichever face is nearest, so a toe that sank deep into
    /// a box's front below its top is pushed back out of the front (the nearest face of a box standing on the
    /// ground would be its bottom, and the toe was pushed down through the ground), and a toe deep in a thin
    /// box's top stays on top. The plant keeps it per contact sphere like the elastic slip and forgets it when
    /// the contact ends; `None` falls back to the nearest face.
    pub fn touch_from(
        &self,
        center: &Vector3<f64>,
        radius: f64,
        entry: Option<Entry>,
    ) -> (Option<Touch>, Option<Entry>) {
        let mut overlaps = Overlaps::default();
        let (h, grad) = self.surface(center.x, center.y);
        let normal = surface_normal(grad);
        let mut ground = Touch {
            depth: (h - center.z) * normal.z + radius,
            normal,
        };
        // Step edges: the riser is a vertical face between the two levels. One touch per sphere has to be the
        // way out of the solid, so where the riser and a floor meet in a concave corner both push together (the
        // sum of the two overlaps, which is the least translation that frees the sphere when they are at right
        // angles). Taking only the deeper of the two lets the other sink in: a toe wedged at the foot of a riser
        // was pushed out sideways while it sank through the floor.
        let eps = 1e-9;
        for (at, _) in &self.steps {
            let to_face = (center.x - at).abs();
            // Within a radius of the face, or inside the upper side with the face nearer than its top.
            if to_face >= radius.max(ground.depth - radius) {
                continue;
            }
            let other_x = if center.x >= *at { at - eps } else { at + eps };
            let (other_h, other_grad) = self.surface(other_x, center.y);
            // Horizontal, from the face toward the centre's side.
            let away = Vector3::new(if center.x >= *at { 1.0 } else { -1.0 }, 0.0, 0.0);
            if other_h > h && to_face < radius {
                // On the lower side, facing the riser of the upper one.
                if center.z < other_h {
                    let v = away * (radius - to_face) + ground.normal * ground.depth.max(0.0);
                    ground = Touch {
                        depth: v.norm(),
                        normal: v.normalize(),
                    };
                } else {
                    // Above the riser: its top edge is a convex corner, one point.
                    let corner = Vector3::new(*at, center.y, other_h);
                    overlaps.offer(sphere_vs_point(center, radius, &corner, &away));
                }
            } else if other_h < h && center.z < h {
                // Inside the upper side below its top (a toe come back under the edge of a step down, or run into
                // a step up): out through the face onto the lower floor, if that is nearer than the top.
                let floor_normal = surface_normal(other_grad);
                let floor = radius - (center.z - other_h) * floor_normal.z;
                let v = -away * (to_face + radius) + floor_normal * floor.max(0.0);
                if v.norm() < ground.depth {
                    ground = Touch {
                        depth: v.norm(),
                        normal: v.normalize(),
                    };
                }
            }
        }
        // The ground, every solid and every pebble the sphere overlaps push it out together: where two meet in a
        // concave corner (a box's face and the ground, a low HC tile's top and its higher neighbour's riser, a
        // half-buried pebble and the ground) the deepest alone would let the others sink in. The surfaces took turns:
        // a toe held against a box's face at ground level was pushed up by the ground in one step and back by the
        // face in the next, and it worked its way 10 mm into the face until its centre was inside.
        overlaps.offer(ground);
        // The face to remember is the deepest solid's (none once the sphere is clear of every solid: its centre
        // meets the next one from outside, which sets the face anew).
        let mut deepest_solid: Option<(Touch, Entry)> = None;
        let mut on_the_surface = false;
        for (id, s) in self.nearby_solids(center, radius) {
            let entered = entry.filter(|e| e.solid == id).map(|e| e.face);
            let (t, face) = sphere_vs_box(center, radius, s, entered);
            if t.depth.is_nan() || t.depth <= 0.0 {
                continue;
            }
            if deepest_solid.is_none_or(|(d, _)| t.depth > d.depth) {
                deepest_solid = Some((t, Entry { solid: id, face }));
            }
            // A face against a neighbour (two HC tiles, two boxes side by side) is inside the terrain, not on it:
            // it pushes nothing, or a toe sunk into the taller one near their border would be pushed sideways.
            let on_face = center - t.normal * (radius - t.depth);
            let covered = self
                .nearby_solids(center, radius)
                .any(|(other, o)| other != id && o.holds(&on_face, 1e-9));
            if !covered {
                overlaps.offer(t);
                on_the_surface = true;
            }
        }
        // Sunk where every face it overlaps is against a neighbour: out of the deepest solid.
        if let (Some((t, _)), false) = (deepest_solid, on_the_surface) {
            overlaps.offer(t);
        }
        for b in &self.pebble_buckets {
            for id in b.near(center.x, center.y, radius) {
                let p = &self.pebbles[id as usize];
                let d = center - p.center;
                let dist = d.norm();
                if dist > 1e-12 {
                    overlaps.offer(Touch {
                        depth: radius + p.radius - dist,
                        normal: d / dist,
                    });
                }
            }
        }
        (overlaps.way_out(), deepest_solid.map(|(_, entry)| entry))
    }

    /// The feature a contact rests on: the first whose extent holds `point`, the deepest point of a touching
    /// sphere (inside the solid it touches). A step holds everything from its riser on, a slope from its start, a
    /// box its solid, and a field of pebbles, tiles or heights its whole region, the ground between them included.
    /// `None` is the plain ground: a run whose contacts never leave it never met its course.
    pub fn feature_at(&self, point: &Vector3<f64>) -> Option<usize> {
        let within = |v: f64, range: [f64; 2]| range[0] <= v && v <= range[1];
        self.spec.features.iter().position(|f| match f {
            Feature::Step { at, .. } => point.x >= *at,
            Feature::Slope { start, .. } => point.x > *start,
            Feature::Bump { at, length, .. } => (point.x - at).abs() < length / 2.0,
            Feature::Box { center, size } => (0..3).all(|i| {
                within(
                    point[i],
                    [center[i] - size[i] / 2.0, center[i] + size[i] / 2.0],
                )
            }),
            Feature::Pebbles { x, y, .. } | Feature::Hc { x, y, .. } => {
                within(point.x, *x) && within(point.y, *y)
            }
            Feature::Heightfield {
                origin,
                spacing,
                rows,
                cols,
                ..
            } => {
                within(
                    point.x,
                    [origin[0], origin[0] + spacing * (*cols - 1) as f64],
                ) && within(
                    point.y,
                    [origin[1], origin[1] + spacing * (*rows - 1) as f64],
                )
            }
        })
    }

    /// The solids a sphere may touch, each with its index among the boxes, then the tiles (`Entry::solid`).
    fn nearby_solids<'a>(
        &'a self,
        center: &'a Vector3<f64>,
        radius: f64,
    ) -> impl Iterator<Item = (usize, &'a Solid)> + 'a {
        let boxes = self.boxes.len();
        let tiles = self.tile_buckets.iter().flat_map(move |(first, b)| {
            b.near(center.x, center.y, radius).map(move |id| {
                let tile = first + id as usize;
                (boxes + tile, &self.tiles[tile])
            })
        });
        self.boxes.iter().enumerate().chain(tiles)
    }

    /// Box obstacles and tiles, as (min, max) corners, for drawing.
    pub fn boxes(&self) -> impl Iterator<Item = (Vector3<f64>, Vector3<f64>)> + '_ {
        self.boxes.iter().chain(&self.tiles).map(|s| (s.min, s.max))
    }

    /// Pebbles as (centre, radius), for drawing.
    pub fn pebbles(&self) -> impl Iterator<Item = (Vector3<f64>, f64)> + '_ {
        self.pebbles.iter().map(|p| (p.center, p.radius))
    }
}

/// A sphere against the closest point of a solid; `inside_normal` is used when the centre is at that point.
fn sphere_vs_point(
    center: &Vector3<f64>,
    radius: f64,
    closest: &Vector3<f64>,
    inside_normal: &Vector3<f64>,
) -> Touch {
    let d = center - closest;
    let dist = d.norm();
    if dist > 1e-12 {
        Touch {
            depth: radius - dist,
            normal: d / dist,
        }
    } else {
        Touch {
            depth: radius,
            normal: *inside_normal,
        }
    }
}

/// The face by which a contact sphere's centre entered a solid (or would, while it is still outside), and which
/// solid: its index among the terrain's boxes, then its tiles. Kept per solid, so a sphere that slides from one
/// solid into its neighbour meets the neighbour's faces afresh rather than leaving it by the face it entered the
/// first by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Entry {
    pub solid: usize,
    pub face: Face,
}

/// A face of an axis-aligned box, named by its outward normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Face {
    MinX,
    MaxX,
    MinY,
    MaxY,
    MinZ,
    MaxZ,
}

impl Face {
    const ALL: [Face; 6] = [
        Face::MinX,
        Face::MaxX,
        Face::MinY,
        Face::MaxY,
        Face::MinZ,
        Face::MaxZ,
    ];

    fn normal(self) -> Vector3<f64> {
        match self {
            Face::MinX => -Vector3::x(),
            Face::MaxX => Vector3::x(),
            Face::MinY => -Vector3::y(),
            Face::MaxY => Vector3::y(),
            Face::MinZ => -Vector3::z(),
            Face::MaxZ => Vector3::z(),
        }
    }

    /// How far a point lies outside this face's plane (negative: on the solid's side).
    fn outside(self, p: &Vector3<f64>, s: &Solid) -> f64 {
        match self {
            Face::MinX => s.min.x - p.x,
            Face::MaxX => p.x - s.max.x,
            Face::MinY => s.min.y - p.y,
            Face::MaxY => p.y - s.max.y,
            Face::MinZ => s.min.z - p.z,
            Face::MaxZ => p.z - s.max.z,
        }
    }
}

/// A sphere against a box, and the face its centre is (or would be) inside by. While the centre is outside, the
/// closest point of the box (a face, an edge or a corner) gives the touch, and the face whose plane the centre
/// is farthest beyond is the one it would cross last on its way in: that is the entry face. Once the centre is
/// inside, it goes back out through `entry` (the nearest face when there is none).
fn sphere_vs_box(
    center: &Vector3<f64>,
    radius: f64,
    s: &Solid,
    entry: Option<Face>,
) -> (Touch, Face) {
    let (beyond, outside) = Face::ALL
        .into_iter()
        .map(|f| (f, f.outside(center, s)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("six faces");
    if outside > 0.0 {
        let closest = Vector3::new(
            center.x.clamp(s.min.x, s.max.x),
            center.y.clamp(s.min.y, s.max.y),
            center.z.clamp(s.min.z, s.max.z),
        );
        return (
            sphere_vs_point(center, radius, &closest, &beyond.normal()),
            beyond,
        );
    }
    // Inside: `beyond` is the nearest face (the least negative distance).
    let face = entry.unwrap_or(beyond);
    (
        Touch {
            depth: radius - face.outside(center, s),
            normal: face.normal(),
        },
        face,
    )
}

/// The overlaps of one sphere with the terrain's surfaces, each taken as the half-space behind its surface at the
/// deepest point: the deepest few, since a toe touches at most three or four surfaces at once.
#[derive(Default)]
struct Overlaps {
    touches: [Touch; Overlaps::KEPT],
    len: usize,
}

impl Overlaps {
    const KEPT: usize = 6;

    fn offer(&mut self, t: Touch) {
        // A NaN depth (a surface evaluated out of its range) touches nothing.
        if t.depth.is_nan() || t.depth <= 0.0 {
            return;
        }
        if self.len < Overlaps::KEPT {
            self.touches[self.len] = t;
            self.len += 1;
        } else if let Some(shallowest) = (0..self.len)
            .min_by(|&i, &j| self.touches[i].depth.total_cmp(&self.touches[j].depth))
            .filter(|&i| self.touches[i].depth < t.depth)
        {
            self.touches[shallowest] = t;
        }
    }

    /// The least translation v that takes the sphere out of every overlap at once: v·nᵢ ≥ δᵢ for each. One overlap
    /// alone where its push frees the others (surfaces near parallel, or barely touched); in a corner two or three
    /// bind, and at right angles v is their sum. A sphere squeezed between opposite surfaces (a slot narrower than
    /// the toe) has no way out of all: the overlap most opposed to the deepest is left out until one exists, so the
    /// deepest wall and the floor still push together.
    fn way_out(&self) -> Option<Touch> {
        let mut touches = self.touches;
        let mut len = self.len;
        let deepest = touches[..len]
            .iter()
            .max_by(|a, b| a.depth.total_cmp(&b.depth))
            .copied()?;
        loop {
            if let Some(push) = least_push(&touches[..len]) {
                return Some(push);
            }
            let opposed = (0..len)
                .min_by(|&i, &j| {
                    let dot = |k: usize| touches[k].normal.dot(&deepest.normal);
                    dot(i).total_cmp(&dot(j))
                })
                .expect("an infeasible set has two overlaps or more");
            touches[opposed] = touches[len - 1];
            len -= 1;
        }
    }
}

/// The least v with v·nᵢ ≥ δᵢ for every touch, if any, as a touch: the one set of binding touches (at most three in
/// space) whose push has non-negative shares and frees the rest, which is the optimum of this small convex problem.
/// One touch that frees the others is returned as it is, to the bit.
fn least_push(touches: &[Touch]) -> Option<Touch> {
    let frees_all = |v: &Vector3<f64>| touches.iter().all(|t| v.dot(&t.normal) >= t.depth - 1e-12);
    for t in touches {
        if frees_all(&(t.normal * t.depth)) {
            return Some(*t);
        }
    }
    let as_touch = |v: Vector3<f64>| Touch {
        depth: v.norm(),
        normal: v.normalize(),
    };
    let n = touches.len();
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (&touches[i], &touches[j]);
            let c = a.normal.dot(&b.normal);
            let det = 1.0 - c * c;
            if det < 1e-9 {
                continue;
            }
            let (share_a, share_b) = ((a.depth - c * b.depth) / det, (b.depth - c * a.depth) / det);
            let v = a.normal * share_a + b.normal * share_b;
            if share_a >= 0.0 && share_b >= 0.0 && frees_all(&v) {
                return Some(as_touch(v));
            }
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let normals = Matrix3::from_rows(&[
                    touches[i].normal.transpose(),
                    touches[j].normal.transpose(),
                    touches[k].normal.transpose(),
                ]);
                let Some(inverse) = normals.try_inverse() else {
                    continue;
                };
                // Three binding surfaces fix v itself (N v = δ); its shares λ are those with v = Nᵀ λ.
                let depths = Vector3::new(touches[i].depth, touches[j].depth, touches[k].depth);
                let v = inverse * depths;
                let shares = inverse.transpose() * v;
                if shares.iter().all(|&s| s >= 0.0) && frees_all(&v) {
                    return Some(as_touch(v));
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terrain(features: Vec<Feature>) -> Terrain {
        Terrain::new(TerrainSpec {
            features,
            ..Default::default()
        })
        .unwrap()
    }

    #[test]
    fn flat_ground_depth_is_radius_minus_height() {
        let t = Terrain::default();
        let touch = t.touch(&Vector3::new(0.3, -0.2, 0.008), 0.01).unwrap();
        assert!((touch.depth - 0.002).abs() < 1e-12);
        assert_eq!(touch.normal, Vector3::z());
        assert!(t.touch(&Vector3::new(0.0, 0.0, 0.0101), 0.01).is_none());
    }

    #[test]
    fn a_toe_against_a_step_face_meets_a_horizontal_normal() {
        let t = terrain(vec![Feature::Step {
            at: 1.0,
            height: 0.02,
        }]);
        // Sphere centre 5 mm above ground, 8 mm before the face: it touches the face, not the ground.
        let touch = t.touch(&Vector3::new(0.992, 0.0, 0.011), 0.01).unwrap();
        assert!((touch.depth - 0.002).abs() < 1e-9, "{touch:?}");
        assert!((touch.normal - (-Vector3::x())).norm() < 1e-9);
        // On top of the step the ground is 2 cm higher.
        assert!((t.height_at(1.5, 0.0) - 0.02).abs() < 1e-12);
        // Stepping down: the upper edge is felt from the low side only near the corner.
        let down = terrain(vec![Feature::Step {
            at: 1.0,
            height: -0.07,
        }]);
        let touch = down.touch(&Vector3::new(1.005, 0.0, 0.003), 0.01).unwrap();
        assert!(touch.normal.x > 0.0 && touch.normal.z > 0.0, "{touch:?}");
    }

    #[test]
    fn a_toe_back_under_the_edge_of_a_step_down_is_pushed_out_through_the_riser() {
        let down = terrain(vec![Feature::Step {
            at: 0.8,
            height: -0.07,
        }]);
        // A toe on the lower level slid 3 mm back under the upper level's edge, its centre 1 cm above the lower
        // level and 6 cm below the top: the nearest surface is the riser, not the top.
        let touch = down.touch(&Vector3::new(0.797, 0.0, -0.06), 0.01).unwrap();
        assert!((touch.normal - Vector3::x()).norm() < 1e-12, "{touch:?}");
        assert!((touch.depth - 0.013).abs() < 1e-9, "{touch:?}");
        // The same against a step up, from the low side: 2 mm into the riser, 1.5 cm below its top.
        let up = terrain(vec![Feature::Step {
            at: 1.0,
            height: 0.02,
        }]);
        // Out through the face it lands 5 mm deep in the lower floor: the way out is the sum of both.
        let touch = up.touch(&Vector3::new(1.002, 0.0, 0.005), 0.01).unwrap();
        let way_out = Vector3::new(-0.012, 0.0, 0.005);
        assert!(
            (touch.normal - way_out.normalize()).norm() < 1e-12,
            "{touch:?}"
        );
        assert!((touch.depth - way_out.norm()).abs() < 1e-9, "{touch:?}");
        // Just under the top the top is nearer: pushed up as before.
        let touch = up.touch(&Vector3::new(1.005, 0.0, 0.018), 0.01).unwrap();
        assert!((touch.normal - Vector3::z()).norm() < 1e-12, "{touch:?}");
        assert!((touch.depth - 0.012).abs() < 1e-9, "{touch:?}");
    }

    #[test]
    fn a_toe_in_the_corner_at_the_foot_of_a_riser_is_held_by_floor_and_face_together() {
        let down = terrain(vec![Feature::Step {
            at: 0.8,
            height: -0.07,
        }]);
        // 5 mm into the floor and 5 mm into the face: pushed out up and away from the face at once.
        let touch = down.touch(&Vector3::new(0.805, 0.0, -0.065), 0.01).unwrap();
        let way_out = Vector3::new(0.005, 0.0, 0.005);
        assert!(
            (touch.normal - way_out.normalize()).norm() < 1e-12,
            "{touch:?}"
        );
        assert!((touch.depth - way_out.norm()).abs() < 1e-9, "{touch:?}");
        // Away from the face, the floor alone.
        let touch = down.touch(&Vector3::new(0.85, 0.0, -0.065), 0.01).unwrap();
        assert_eq!(touch.normal, Vector3::z());
        assert!((touch.depth - 0.005).abs() < 1e-12);
    }

    #[test]
    fn box_obstacle_faces_and_top() {
        let t = terrain(vec![Feature::Box {
            center: [1.0, 0.0, 0.01],
            size: [0.04, 1.0, 0.02],
        }]);
        let front = t.touch(&Vector3::new(0.975, 0.0, 0.01), 0.01).unwrap();
        assert!(
            (front.normal + Vector3::x()).norm() < 1e-12 && (front.depth - 0.005).abs() < 1e-12
        );
        let top = t.touch(&Vector3::new(1.0, 0.0, 0.025), 0.01).unwrap();
        assert!((top.normal - Vector3::z()).norm() < 1e-12 && (top.depth - 0.005).abs() < 1e-12);
    }

    /// E2's box: 30 mm tall, standing on the ground, its front face at x = 0.35.
    fn e2_box() -> Terrain {
        terrain(vec![Feature::Box {
            center: [0.375, 0.0, 0.015],
            size: [0.05, 0.2, 0.03],
        }])
    }

    /// Drives a sphere along a path, carrying the face from query to query as the plant does.
    fn drive(t: &Terrain, path: &[Vector3<f64>], radius: f64) -> Vec<Option<Touch>> {
        let mut entry = None;
        path.iter()
            .map(|c| {
                let (touch, face) = t.touch_from(c, radius, entry);
                entry = face;
                touch
            })
            .collect()
    }

    #[test]
    fn a_toe_driven_into_a_box_face_below_its_top_is_pushed_back_out_of_the_front() {
        let t = e2_box();
        // At mid-height and 12 mm above the ground (clear of it), from 5 mm before touching to 30 mm into the
        // face: the centre ends 20 mm inside, where the top (15 mm) or the bottom (12 mm) is nearer than the front.
        for z in [0.015, 0.012] {
            let path: Vec<_> = (0..=35)
                .map(|i| Vector3::new(0.335 + 0.001 * i as f64, 0.0, z))
                .collect();
            for (c, touch) in path.iter().zip(drive(&t, &path, 0.01)) {
                let Some(touch) = touch else {
                    assert!(c.x < 0.34, "touching from 0.34 on: {c}");
                    continue;
                };
                assert!(
                    (touch.normal + Vector3::x()).norm() < 1e-12,
                    "out of the front at {c}: {touch:?}"
                );
                assert!((touch.depth - (c.x - 0.34)).abs() < 1e-12, "{touch:?}");
            }
        }
        // Without a history (a sphere placed there), the same centre 2 mm above the bottom leaves downward: the
        // nearest face, what the plant did before it kept the entry face.
        let (placed, _) = t.touch_from(&Vector3::new(0.36, 0.0, 0.002), 0.01, None);
        assert_eq!(placed.unwrap().normal, -Vector3::z());
    }

    #[test]
    fn a_toe_coming_down_on_a_box_top_stays_on_top_even_when_deep() {
        let t = e2_box();
        // Straight down onto the middle of the top, to 25 mm below it: the centre passes the box's mid-height at
        // 15 mm, where the bottom becomes the nearest face.
        let path: Vec<_> = (0..=40)
            .map(|i| Vector3::new(0.375, 0.0, 0.045 - 0.001 * i as f64))
            .collect();
        for (c, touch) in path.iter().zip(drive(&t, &path, 0.01)) {
            let Some(touch) = touch else {
                assert!(c.z > 0.04 - 1e-12, "touching from 40 mm down: {c}");
                continue;
            };
            assert_eq!(touch.normal, Vector3::z(), "at {c}");
            assert!((touch.depth - (0.04 - c.z)).abs() < 1e-12, "{touch:?}");
        }
    }

    /// Two boxes side by side, the second one taller: a centre inside the second leaves it by its own nearest face,
    /// not by the face it entered the first by (here the first's top, which in the second lies 20 mm up).
    #[test]
    fn an_entry_face_belongs_to_its_solid() {
        let t = terrain(vec![
            Feature::Box {
                center: [1.0, 0.0, 0.01],
                size: [0.1, 0.2, 0.02],
            },
            Feature::Box {
                center: [1.1, 0.0, 0.02],
                size: [0.1, 0.2, 0.04],
            },
        ]);
        let on_the_first = Entry {
            solid: 0,
            face: Face::MaxZ,
        };
        // 3 mm past the second's near face (x = 1.05), 15 mm up: its nearest face is that near face.
        let centre = Vector3::new(1.053, 0.0, 0.015);
        let (touch, entry) = t.touch_from(&centre, 0.01, Some(on_the_first));
        let touch = touch.unwrap();
        assert!((touch.normal + Vector3::x()).norm() < 1e-12, "{touch:?}");
        assert_eq!(entry.map(|e| e.solid), Some(1));
        // Its own entry is kept: entered by the second's top, the centre leaves upward however deep it is.
        let by_its_top = Entry {
            solid: 1,
            face: Face::MaxZ,
        };
        let (touch, _) = t.touch_from(&centre, 0.01, Some(by_its_top));
        assert_eq!(touch.unwrap().normal, Vector3::z());
    }

    /// The least push out of each touch, checked against what a corner of right angles must give: the sum.
    fn assert_way_out(touch: Option<Touch>, way_out: Vector3<f64>) {
        let touch = touch.unwrap();
        assert!(
            (touch.normal - way_out.normalize()).norm() < 1e-9
                && (touch.depth - way_out.norm()).abs() < 1e-12,
            "{touch:?}, expected {way_out}"
        );
    }

    #[test]
    fn a_toe_on_a_low_box_against_a_higher_one_is_held_by_top_and_riser_together() {
        // An HC border: a 20 mm block, then a 60 mm one from x = 0.6.
        let t = terrain(vec![
            Feature::Box {
                center: [0.5, 0.0, 0.01],
                size: [0.2, 0.2, 0.02],
            },
            Feature::Box {
                center: [0.7, 0.0, 0.03],
                size: [0.2, 0.2, 0.06],
            },
        ]);
        // Whichever is deeper, the riser 2 mm and the top 1 mm or the other way round, both push.
        for (into_riser, into_top) in [(0.002, 0.001), (0.001, 0.002)] {
            let centre = Vector3::new(0.6 - 0.01 + into_riser, 0.0, 0.02 + 0.01 - into_top);
            assert_way_out(
                t.touch(&centre, 0.01),
                Vector3::new(-into_riser, 0.0, into_top),
            );
        }
        // On the higher one's top by the border, its top alone: the lower one's face there is inside the terrain.
        assert_way_out(
            t.touch(&Vector3::new(0.601, 0.0, 0.069), 0.01),
            Vector3::new(0.0, 0.0, 0.001),
        );
    }

    #[test]
    fn a_toe_beside_a_half_buried_pebble_is_held_by_pebble_and_ground_together() {
        let mut t = terrain(vec![Feature::Pebbles {
            x: [0.9, 1.1],
            y: [-0.1, 0.1],
            density: 0.0,
            min_size: 0.08,
            max_size: 0.08,
            seed: 0,
        }]);
        // A pebble of radius 40 mm, half in the ground, so its side meets the ground at right angles.
        let pebble = Vector3::new(1.0, 0.0, 0.0);
        t.pebbles.push(Pebble {
            center: pebble,
            radius: 0.04,
        });
        t.pebble_buckets[0].insert(pebble.x, pebble.y, 0);
        // A 10 mm toe 1 mm into the ground and 2 mm into the pebble: both bind.
        let (up, across) = (0.009, (0.048f64.powi(2) - 0.009f64.powi(2)).sqrt());
        let centre = pebble + Vector3::new(-across, 0.0, up);
        let off_the_pebble = (centre - pebble).normalize();
        let touch = t.touch(&centre, 0.01).unwrap();
        let v = touch.normal * touch.depth;
        assert!((v.z - 0.001).abs() < 1e-12, "{touch:?}");
        assert!((v.dot(&off_the_pebble) - 0.002).abs() < 1e-12, "{touch:?}");
    }

    #[test]
    fn a_toe_in_the_inside_corner_of_two_boxes_on_the_ground_is_held_by_all_three() {
        // Two walls meeting at right angles at (1, 1), standing on the ground.
        let t = terrain(vec![
            Feature::Box {
                center: [1.05, 0.5, 0.05],
                size: [0.1, 1.2, 0.1],
            },
            Feature::Box {
                center: [0.5, 1.05, 0.05],
                size: [1.0, 0.1, 0.1],
            },
        ]);
        let centre = Vector3::new(1.0 - 0.01 + 0.003, 1.0 - 0.01 + 0.002, 0.01 - 0.001);
        assert_way_out(t.touch(&centre, 0.01), Vector3::new(-0.003, -0.002, 0.001));
    }

    /// A toe in a slot narrower than itself has no way out of both walls: the deeper wall and the floor push it
    /// together, and the floor is not left out.
    #[test]
    fn a_toe_squeezed_in_a_slot_is_pushed_by_the_deeper_wall_and_the_floor() {
        let wall = |x: f64| Feature::Box {
            center: [x, 0.0, 0.05],
            size: [0.1, 0.2, 0.1],
        };
        // Walls at x ≤ 0.99 and x ≥ 1.005: a 15 mm slot for a 20 mm toe, 3 mm into one wall and 2 mm into the other.
        let t = terrain(vec![wall(0.94), wall(1.055)]);
        let centre = Vector3::new(0.99 + 0.01 - 0.003, 0.0, 0.009);
        assert_way_out(t.touch(&centre, 0.01), Vector3::new(0.003, 0.0, 0.001));
    }

    #[test]
    fn a_toe_at_the_foot_of_a_box_is_held_by_ground_and_face_together() {
        let t = e2_box();
        // 3 mm into the face and 2 mm into the ground: out of both at once, as at a step's riser.
        let (touch, face) = t.touch_from(&Vector3::new(0.343, 0.0, 0.008), 0.01, None);
        let touch = touch.unwrap();
        let way_out = Vector3::new(-0.003, 0.0, 0.002);
        assert!(
            (touch.normal - way_out.normalize()).norm() < 1e-12,
            "{touch:?}"
        );
        assert!((touch.depth - way_out.norm()).abs() < 1e-12, "{touch:?}");
        assert_eq!(
            face,
            Some(Entry {
                solid: 0,
                face: Face::MinX
            })
        );
        // Clear of the ground, the face alone; clear of the box, the ground alone (and no face to remember).
        let (touch, _) = t.touch_from(&Vector3::new(0.343, 0.0, 0.012), 0.01, None);
        assert!((touch.unwrap().normal + Vector3::x()).norm() < 1e-12);
        let (touch, face) = t.touch_from(&Vector3::new(0.3, 0.0, 0.008), 0.01, None);
        assert_eq!(touch.unwrap().normal, Vector3::z());
        assert_eq!(face, None);
        // On the top's front edge (a convex corner) nothing is added: one point, as before.
        let (touch, _) = t.touch_from(&Vector3::new(0.345, 0.0, 0.035), 0.01, None);
        let d = Vector3::new(-0.005, 0.0, 0.005);
        let touch = touch.unwrap();
        assert!((touch.normal - d.normalize()).norm() < 1e-12, "{touch:?}");
        assert!((touch.depth - (0.01 - d.norm())).abs() < 1e-12);
    }

    #[test]
    fn a_contact_is_on_the_feature_whose_solid_holds_its_deepest_point() {
        let t = terrain(vec![
            Feature::Step {
                at: 2.0,
                height: 0.03,
            },
            Feature::Box {
                center: [1.0, 0.1, 0.01],
                size: [0.04, 0.2, 0.02],
            },
        ]);
        // The deepest point of a sphere, as the contact model applies its force there.
        let on = |x: f64, y: f64, z: f64| {
            let (c, r) = (Vector3::new(x, y, z), 0.01);
            let touch = t.touch(&c, r).expect("the sphere touches");
            t.feature_at(&(c - touch.normal * r))
        };
        assert_eq!(on(1.0, 0.1, 0.025), Some(1), "on the box top");
        assert_eq!(on(0.975, 0.1, 0.01), Some(1), "against the box's face");
        // A foot 5 mm beside the box, on the ground around it, never met it.
        assert_eq!(on(1.0, -0.015, 0.005), None);
        assert_eq!(on(0.5, 0.0, 0.005), None);
        assert_eq!(on(1.995, 0.0, 0.01), Some(0), "against the riser");
        assert_eq!(on(2.5, 0.0, 0.035), Some(0), "on the upper level");
    }

    #[test]
    fn slopes_bumps_and_heightfields_shape_the_surface() {
        let t = terrain(vec![
            Feature::Slope {
                start: 1.0,
                end: Some(2.0),
                pitch_deg: 45.0,
            },
            Feature::Bump {
                at: 5.0,
                height: 0.02,
                length: 0.2,
            },
            Feature::Heightfield {
                origin: [10.0, 0.0],
                spacing: 1.0,
                rows: 3,
                cols: 3,
                heights: vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            },
        ]);
        assert!((t.surface(1.5, 0.0).0 - 0.5).abs() < 1e-12);
        assert!((t.surface(3.0, 0.0).0 - 1.0).abs() < 1e-12);
        assert!((t.surface(5.0, 0.0).0 - 1.02).abs() < 1e-12);
        let (h, g) = t.surface(10.5, 0.5);
        assert!((h - 1.25).abs() < 1e-12 && (g[0] - 0.5).abs() < 1e-12);
        assert!((t.surface(11.0, 1.0).0 - 2.0).abs() < 1e-12, "the peak");
        let roll = Terrain::new(TerrainSpec {
            ground: Ground {
                roll_deg: 10.0,
                ..Default::default()
            },
            ..Default::default()
        })
        .unwrap();
        assert!(
            roll.surface(0.0, 1.0).0 > 0.0,
            "roll right side down means the left side is higher"
        );
    }

    #[test]
    fn pebbles_and_tiles_are_seeded() {
        let spec = |seed| {
            vec![
                Feature::Pebbles {
                    x: [0.0, 2.0],
                    y: [-0.5, 0.5],
                    density: 50.0,
                    min_size: 0.01,
                    max_size: 0.03,
                    seed,
                },
                Feature::Hc {
                    x: [3.0, 4.0],
                    y: [-0.5, 0.5],
                    cell: 0.1,
                    max_height: 0.03,
                    seed,
                },
            ]
        };
        let (a, b, c) = (terrain(spec(1)), terrain(spec(1)), terrain(spec(2)));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.pebbles().count(), 100);
        let (center, r) = a.pebbles().next().unwrap();
        let on_top = a
            .touch(&(center + Vector3::new(0.0, 0.0, r + 0.004)), 0.005)
            .unwrap();
        assert!(
            (on_top.depth - 0.001).abs() < 1e-9 && (on_top.normal - Vector3::z()).norm() < 1e-9
        );
        let tile_top = a.height_at(3.05, -0.45);
        assert!((0.0..=0.03).contains(&tile_top));
        let touch = a
            .touch(&Vector3::new(3.05, -0.45, tile_top + 0.004), 0.005)
            .unwrap();
        assert!((touch.depth - 0.001).abs() < 1e-9);
    }

    #[test]
    fn invalid_features_name_their_key() {
        let e = Terrain::new(TerrainSpec {
            features: vec![Feature::Bump {
                at: 0.0,
                height: 0.01,
                length: -1.0,
            }],
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.key, "terrain.feature[0].length");
        let mut spec = TerrainSpec::default();
        spec.material.stiffness = f64::NAN;
        assert_eq!(Terrain::new(spec).unwrap_err().key, "material.stiffness");
        // Infinite sizes, which would have made NaN tiles or an endless bump without a word.
        let bump = Feature::Bump {
            at: 0.0,
            height: 0.01,
            length: f64::INFINITY,
        };
        assert_eq!(refused(vec![bump]).key, "terrain.feature[0].length");
        let slope = Feature::Slope {
            start: 1.0,
            end: Some(f64::INFINITY),
            pitch_deg: 5.0,
        };
        assert_eq!(refused(vec![slope]).key, "terrain.feature[0].end");
        let hc = |x: [f64; 2], cell: f64| Feature::Hc {
            x,
            y: [0.0, 1.0],
            cell,
            max_height: 0.01,
            seed: 1,
        };
        assert_eq!(
            refused(vec![hc([0.0, 1.0], f64::INFINITY)]).key,
            "terrain.feature[0].cell"
        );
        let e = refused(vec![hc([0.0, 1.05], 0.1)]);
        assert!(
            e.key == "terrain.feature[0].x" && e.reason.contains("whole number"),
            "{e}"
        );
        // Pebbles whose grid or count would not fit in memory are refused before anything is allocated.
        let pebbles = |max_size: f64, density: f64| Feature::Pebbles {
            x: [0.0, 20.0],
            y: [0.0, 20.0],
            density,
            min_size: max_size / 2.0,
            max_size,
            seed: 1,
        };
        let e = refused(vec![pebbles(1e-4, 1.0)]);
        assert!(
            e.key == "terrain.feature[0].max_size" && e.reason.contains("at least 0.0063 m"),
            "{e}"
        );
        assert_eq!(
            refused(vec![pebbles(0.03, 1e4)]).key,
            "terrain.feature[0].density"
        );
        Terrain::new(TerrainSpec {
            features: vec![pebbles(0.03, 5.0)],
            ..Default::default()
        })
        .unwrap();
    }

    fn refused(features: Vec<Feature>) -> KeyError {
        Terrain::new(TerrainSpec {
            features,
            ..Default::default()
        })
        .unwrap_err()
    }

    fn field(rows: usize, cols: usize, heights: Vec<f64>) -> Feature {
        Feature::Heightfield {
            origin: [0.0, -1.0],
            spacing: 1.0,
            rows,
            cols,
            heights,
        }
    }

    /// A heightfield is added to the surface inside its grid only, so a border height other than 0 is a cliff the
    /// smooth-surface contact cannot meet (E17's outer rows of ±0.105 m put a toe 8 cm deep).
    #[test]
    fn a_heightfield_whose_border_is_not_zero_is_refused() {
        let e = refused(vec![field(
            3,
            3,
            vec![0.0, 0.105, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0],
        )]);
        assert_eq!(e.key, "terrain.feature[0].heights");
        assert!(e.reason.contains("got 0.105 at row 0, col 1"), "{e}");
        assert!(e.reason.contains("would find itself 0.105 m deep"), "{e}");
        let e = refused(vec![field(
            3,
            3,
            vec![0.0, 0.0, 0.0, 0.0, 0.3, -0.02, 0.0, 0.0, 0.0],
        )]);
        assert!(e.reason.contains("got -0.02 at row 1, col 2"), "{e}");
        Terrain::new(TerrainSpec {
            features: vec![field(
                3,
                3,
                vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0],
            )],
            ..Default::default()
        })
        .unwrap();
    }

    /// Each fault of a heightfield under its own key, and a grid whose size overflows refused, not wrapped (it
    /// passed with no heights in a release build and panicked on the first lookup).
    #[test]
    fn heightfield_faults_name_their_own_key() {
        let key = |f: Feature| refused(vec![f]).key;
        assert_eq!(key(field(1, 3, vec![0.0; 3])), "terrain.feature[0].rows");
        assert_eq!(
            key(field(1 << 32, 1 << 32, vec![])),
            "terrain.feature[0].rows"
        );
        let e = refused(vec![field(3, 3, vec![0.0; 8])]);
        assert_eq!(e.key, "terrain.feature[0].heights");
        assert!(e.reason.contains("3 × 3 = 9 values, got 8"), "{e}");
        let mut nan = vec![0.0; 9];
        nan[4] = f64::NAN;
        let e = refused(vec![field(3, 3, nan)]);
        assert_eq!(e.key, "terrain.feature[0].heights");
        assert!(e.reason.contains("NaN at row 1, col 1"), "{e}");
        let mut f = field(3, 3, vec![0.0; 9]);
        if let Feature::Heightfield { origin, .. } = &mut f {
            origin[1] = f64::INFINITY;
        }
        assert_eq!(key(f), "terrain.feature[0].origin");
        let mut f = field(3, 3, vec![0.0; 9]);
        if let Feature::Heightfield { spacing, .. } = &mut f {
            *spacing = 0.0;
        }
        assert_eq!(key(f), "terrain.feature[0].spacing");
        let mut spec = TerrainSpec::default();
        spec.ground.height = f64::NAN;
        let e = Terrain::new(spec).unwrap_err();
        assert_eq!(e.to_string(), "ground.height: must be finite, got NaN");
    }

    /// A sphere wider than the pebbles reaches past the next cell of the pebble grid (cell = the largest
    /// diameter): a pebble at the far edge of that cell touches it and must be found.
    #[test]
    fn a_sphere_wider_than_the_pebbles_finds_one_beyond_the_next_cell() {
        let mut t = terrain(vec![Feature::Pebbles {
            x: [0.0, 0.1],
            y: [0.0, 0.01],
            density: 0.0,
            min_size: 0.01,
            max_size: 0.01,
            seed: 0,
        }]);
        // One pebble of radius 5 mm at x = 20.1 mm (cell 2), a 20 mm sphere over x = 9.9 mm (cell 0), just clear of
        // the ground: 22.5 mm apart, 25 mm of radii.
        t.pebbles.push(Pebble {
            center: Vector3::new(0.0201, 0.005, 0.0),
            radius: 0.005,
        });
        t.pebble_buckets[0].insert(0.0201, 0.005, 0);
        let center = Vector3::new(0.0099, 0.005, 0.0201);
        let d = (center - t.pebbles[0].center).norm();
        assert!(d < 0.025);
        let touch = t.touch(&center, 0.02).expect("the pebble touches");
        assert!((touch.depth - (0.025 - d)).abs() < 1e-12, "{touch:?}");
    }

    /// Likewise a sphere wider than the HC tiles' half side reaches tiles two cells away.
    #[test]
    fn a_sphere_wider_than_half_a_tile_finds_the_tile_beyond_the_next() {
        let t = terrain(vec![Feature::Hc {
            x: [0.0, 0.1],
            y: [0.0, 0.02],
            cell: 0.02,
            max_height: 0.0,
            seed: 0,
        }]);
        // A 35 mm sphere over tile 0's centre reaches 35 mm along x: into tile 2 (from x = 0.04), whose centre is
        // two cells away.
        let near: Vec<u32> = t.tile_buckets[0].1.near(0.01, 0.01, 0.035).collect();
        assert!(near.contains(&2), "{near:?}");
    }
}
