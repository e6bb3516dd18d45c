//! Generated scenes whose parts stand at many angles: a city, a forest of boxes and a
//! yard of machine parts. Each part is axis aligned in a frame of its own, so a hierarchy
//! that orients its boxes node by node can follow them where one frame for the whole
//! scene cannot. All are deterministic in their seed; up is +Y.

use super::Mesh;
use crate::rng::Rng;
use glam::{Mat3, Quat, Vec3};
use std::f32::consts::{FRAC_PI_2, TAU};

/// Triangles being gathered for a generated mesh.
#[derive(Default)]
struct Sink {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl Sink {
    fn vertex(&mut self, p: Vec3) -> u32 {
        self.positions.push(p);
        self.positions.len() as u32 - 1
    }

    /// Two triangles over the quad a b c d (in order around it).
    fn quad(&mut self, [a, b, c, d]: [Vec3; 4]) {
        let i = [a, b, c, d].map(|p| self.vertex(p));
        self.triangles.push([i[0], i[1], i[2]]);
        self.triangles.push([i[0], i[2], i[3]]);
    }

    /// A closed box of half extents `half`, turned by `rot` about its centre `at`.
    fn cuboid(&mut self, at: Vec3, half: Vec3, rot: Mat3) {
        let corner =
            |i: usize| at + rot * (half * Vec3::new(sign(i & 1), sign(i & 2), sign(i & 4)));
        for face in super::generate::CUBE_FACES {
            self.quad(face.map(corner));
        }
    }

    /// A closed prism of `sides` sides about the local Y axis: radius `r`, from local
    /// height 0 to `h`, placed by `rot` at `base`.
    fn cylinder(&mut self, base: Vec3, r: f32, h: f32, sides: u32, rot: Mat3) {
        let ring = |k: u32, y: f32| {
            let a = TAU * k as f32 / sides as f32;
            base + rot * Vec3::new(r * a.cos(), y, r * a.sin())
        };
        for k in 0..sides {
            self.quad([ring(k, 0.0), ring(k, h), ring(k + 1, h), ring(k + 1, 0.0)]);
        }
        for y in [0.0, h] {
            let outline: Vec<Vec3> = (0..sides).map(|k| ring(k, y)).collect();
            self.fan(&outline);
        }
    }

    /// A convex polygon as a fan of triangles from its first corner.
    fn fan(&mut self, outline: &[Vec3]) {
        let i: Vec<u32> = outline.iter().map(|&p| self.vertex(p)).collect();
        for k in 1..i.len().saturating_sub(1) {
            self.triangles.push([i[0], i[k], i[k + 1]]);
        }
    }

    fn into_mesh(self, name: String) -> Mesh {
        Mesh {
            positions: self.positions,
            triangles: self.triangles,
            name,
        }
    }
}

/// −1 for a clear bit, +1 for a set one.
fn sign(bit: usize) -> f32 {
    if bit == 0 {
        -1.0
    } else {
        1.0
    }
}

/// A rotation drawn uniformly from all rotations (Shoemake's method).
fn random_rotation(rng: &mut Rng) -> Mat3 {
    let (u1, u2, u3) = (rng.f32(), rng.f32() * TAU, rng.f32() * TAU);
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = Quat::from_xyzw(a * u2.sin(), a * u2.cos(), b * u3.sin(), b * u3.cos());
    Mat3::from_quat(q.normalize())
}

/// Width of a city's lot: one building per lot, streets between them.
const LOT: f32 = 14.0;

/// A city of `buildings` buildings on a ground of four huge triangles. The city is cut
/// into districts (one per 150 buildings) whose streets run at a yaw of their own; each
/// building stands on its district's grid, turned a few degrees more, one in eight at a
/// yaw of its own. A building is a prism over a rectangle with up to two corners cut,
/// its walls split into one to three storeys, under a flat roof: 10 to 40 triangles.
pub fn city(buildings: usize, seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    let half = 0.5 * LOT * (buildings.max(1) as f32).sqrt() * 1.3;
    let districts: Vec<(Vec3, f32)> = (0..buildings.div_ceil(150).max(1))
        .map(|_| {
            let at = Vec3::new(rng.range(-half, half), 0.0, rng.range(-half, half));
            (at, rng.range(0.0, FRAC_PI_2))
        })
        .collect();
    let nearest = Nearest::new(districts.iter().map(|d| d.0).collect(), half);
    let mut sink = Sink::default();
    let ground = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(x, z)| Vec3::new(x * 1.1 * half, 0.0, z * 1.1 * half));
    for k in 0..4 {
        let c = sink.vertex(Vec3::ZERO);
        let (a, b) = (sink.vertex(ground[k]), sink.vertex(ground[(k + 1) % 4]));
        sink.triangles.push([c, b, a]);
    }
    let mut lots = std::collections::HashSet::new();
    let mut placed = 0;
    // Each try either places a building or finds its lot taken; the bound keeps a city
    // too crowded for its ground from looping forever.
    for _ in 0..buildings * 40 {
        if placed == buildings {
            break;
        }
        let p = Vec3::new(rng.range(-half, half), 0.0, rng.range(-half, half));
        let d = nearest.of(p);
        let (origin, yaw) = &districts[d];
        // The lot on the district's grid that holds p.
        let to_grid = Mat3::from_rotation_y(-yaw);
        let g = to_grid * (p - *origin) / LOT;
        let (i, j) = (g.x.round() as i32, g.z.round() as i32);
        if !lots.insert((d, i, j)) {
            continue;
        }
        let centre =
            *origin + Mat3::from_rotation_y(*yaw) * Vec3::new(i as f32, 0.0, j as f32) * LOT;
        let own_yaw = if rng.below(8) == 0 {
            rng.range(0.0, TAU)
        } else {
            yaw + rng.range(-0.06, 0.06)
        };
        building(&mut sink, &mut rng, centre, own_yaw);
        placed += 1;
    }
    sink.into_mesh(format!("<city {placed}>"))
}

/// The nearest of a set of points in the XZ plane within ±`half`, found through a grid of
/// about one point per cell, so that a city of a million buildings is placed in seconds.
/// The answer is the brute-force one: the least distance, the lowest index among equals.
struct Nearest {
    points: Vec<Vec3>,
    /// Indices of the points in each cell, row-major.
    cells: Vec<Vec<u32>>,
    side: usize,
    lo: f32,
    cell: f32,
}

impl Nearest {
    fn new(points: Vec<Vec3>, half: f32) -> Self {
        let side = (points.len() as f32).sqrt().ceil().max(1.0) as usize;
        let cell = (2.0 * half / side as f32).max(f32::MIN_POSITIVE);
        let mut n = Nearest {
            points: Vec::new(),
            cells: vec![Vec::new(); side * side],
            side,
            lo: -half,
            cell,
        };
        for (i, p) in points.iter().enumerate() {
            let (u, v) = n.cell_of(*p);
            n.cells[v * side + u].push(i as u32);
        }
        n.points = points;
        n
    }

    fn cell_of(&self, p: Vec3) -> (usize, usize) {
        let at = |x: f32| (((x - self.lo) / self.cell) as usize).min(self.side - 1);
        (at(p.x), at(p.z))
    }

    /// The index of the point nearest `p`: rings of cells around p's cell are searched
    /// until no unsearched cell can hold a nearer point.
    fn of(&self, p: Vec3) -> usize {
        let (u, v) = self.cell_of(p);
        let mut best = (f32::INFINITY, usize::MAX);
        for ring in 0..self.side {
            // Every cell outside this ring is at least `ring` cells away from p's cell.
            if best.0 < ring.saturating_sub(1) as f32 * self.cell {
                break;
            }
            let (u0, u1) = (u.saturating_sub(ring), (u + ring).min(self.side - 1));
            let (v0, v1) = (v.saturating_sub(ring), (v + ring).min(self.side - 1));
            for cv in v0..=v1 {
                for cu in u0..=u1 {
                    if cu.abs_diff(u).max(cv.abs_diff(v)) != ring {
                        continue;
                    }
                    for &i in &self.cells[cv * self.side + cu] {
                        let d = self.points[i as usize].distance(p);
                        if (d, i as usize) < best {
                            best = (d, i as usize);
                        }
                    }
                }
            }
        }
        best.1
    }
}

/// One building of [`city`] at `centre`, turned by `yaw` about +Y.
fn building(sink: &mut Sink, rng: &mut Rng, centre: Vec3, yaw: f32) {
    let (w, d) = (rng.range(2.5, 5.5), rng.range(2.5, 5.5));
    let cut = rng.range(0.6, 1.6);
    let corners = [(-w, -d), (w, -d), (w, d), (-w, d)];
    let mut outline: Vec<(f32, f32)> = Vec::new();
    let cuts = rng.below(3);
    for (k, &(x, z)) in corners.iter().enumerate() {
        if k < cuts {
            // The corner replaced by two points `cut` along its two walls.
            let (prev, next) = (corners[(k + 3) % 4], corners[(k + 1) % 4]);
            let toward = |(tx, tz): (f32, f32), len: f32| {
                let (dx, dz) = (tx - x, tz - z);
                let n = (dx * dx + dz * dz).sqrt();
                (x + dx / n * len, z + dz / n * len)
            };
            outline.push(toward(prev, cut));
            outline.push(toward(next, cut));
        } else {
            outline.push((x, z));
        }
    }
    let storeys = 1 + rng.below(3);
    let storey = rng.range(3.0, 4.5);
    let rot = Mat3::from_rotation_y(yaw);
    let at = |(x, z): (f32, f32), y: f32| centre + rot * Vec3::new(x, y, z);
    let n = outline.len();
    for s in 0..storeys {
        let (y0, y1) = (s as f32 * storey, (s + 1) as f32 * storey);
        for k in 0..n {
            let (a, b) = (outline[k], outline[(k + 1) % n]);
            sink.quad([at(a, y0), at(b, y0), at(b, y1), at(a, y1)]);
        }
    }
    let top = storeys as f32 * storey;
    let roof: Vec<Vec3> = outline.iter().map(|&c| at(c, top)).collect();
    sink.fan(&roof);
}

/// A forest of `count` boxes, each turned by a rotation of its own: posts, planks and
/// blocks (sides 0.2 to 3) scattered through a cube, 12 triangles each.
pub fn box_forest(count: usize, seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    let side = 2.5 * (count.max(1) as f32).cbrt();
    let mut sink = Sink::default();
    for _ in 0..count {
        let at = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * side;
        let half = 0.5
            * Vec3::new(
                rng.range(0.2, 3.0),
                rng.range(0.2, 3.0),
                rng.range(0.2, 3.0),
            );
        let rot = random_rotation(&mut rng);
        sink.cuboid(at, half, rot);
    }
    sink.into_mesh(format!("<box forest {count}>"))
}

/// `count` machine parts, each turned by a rotation of its own, on a grid of spacing 12:
/// a base plate with bosses (16-sided cylinders) and stiffening ribs, all axis aligned in
/// the part's frame, about 215 triangles a part.
pub fn machine_parts(count: usize, seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    let per_row = (count.max(1) as f32).sqrt().ceil() as usize;
    let mut sink = Sink::default();
    for k in 0..count {
        let at = Vec3::new((k % per_row) as f32, 0.0, (k / per_row) as f32) * 12.0
            + Vec3::new(0.0, rng.range(0.0, 4.0), 0.0);
        let rot = random_rotation(&mut rng);
        part(&mut sink, &mut rng, at, rot);
    }
    sink.into_mesh(format!("<machine parts {count}>"))
}

/// One part of [`machine_parts`], centred on `at` and turned by `rot`.
fn part(sink: &mut Sink, rng: &mut Rng, at: Vec3, rot: Mat3) {
    let plate = Vec3::new(
        rng.range(2.0, 4.0),
        rng.range(0.2, 0.5),
        rng.range(1.5, 3.0),
    );
    sink.cuboid(at, plate, rot);
    let place = |local: Vec3| at + rot * local;
    for _ in 0..2 + rng.below(3) {
        let x = rng.range(-0.7, 0.7) * plate.x;
        let z = rng.range(-0.7, 0.7) * plate.z;
        let r = rng.range(0.3, 0.8);
        let h = rng.range(0.8, 2.5);
        sink.cylinder(place(Vec3::new(x, plate.y, z)), r, h, 16, rot);
    }
    for _ in 0..1 + rng.below(3) {
        let along_x = rng.below(2) == 0;
        let len = if along_x { plate.x } else { plate.z } * rng.range(0.5, 0.95);
        let half = if along_x {
            Vec3::new(len, 0.5, 0.08)
        } else {
            Vec3::new(0.08, 0.5, len)
        };
        let off = rng.range(-0.8, 0.8);
        let local = if along_x {
            Vec3::new(0.0, plate.y + 0.5, off * plate.z)
        } else {
            Vec3::new(off * plate.x, plate.y + 0.5, 0.0)
        };
        sink.cuboid(place(local), half, rot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid's nearest point is brute force's, ties to the lower index included.
    #[test]
    fn nearest_equals_brute_force() {
        let mut rng = Rng::new(5);
        for count in [1, 2, 7, 150, 1000] {
            let mut pts: Vec<Vec3> = (0..count)
                .map(|_| Vec3::new(rng.range(-50.0, 50.0), 0.0, rng.range(-50.0, 50.0)))
                .collect();
            // A duplicate: equal distances go to the lower index.
            pts.push(pts[0]);
            let grid = Nearest::new(pts.clone(), 50.0);
            for _ in 0..2000 {
                let p = Vec3::new(rng.range(-50.0, 50.0), 0.0, rng.range(-50.0, 50.0));
                let want = (0..pts.len())
                    .min_by(|&a, &b| pts[a].distance(p).total_cmp(&pts[b].distance(p)))
                    .unwrap();
                assert_eq!(grid.of(p), want, "{count} points, query {p}");
            }
        }
    }
}
