//! Friction that varies with position: the coefficient of a contact as a function of its world
//! position, written over a [`Scalar`] so that dual numbers carry `d mu / d r` into the exact
//! Jacobian.
//!
//! Every edge between two materials is the smooth step `(1 + tanh(s / w)) / 2` of a signed
//! distance `s` [m] over a width `w` [m]: half the change of `mu` happens within `0.55 w` of
//! the edge, 96 % within `2 w`.

use crate::dual::Scalar;
use crate::error::{require_finite, require_non_negative, require_positive, InvalidParameter};

/// How the friction coefficient [-] depends on the world position `(x, y)` [m].
#[derive(Clone, Debug, PartialEq)]
pub enum SurfaceKind {
    /// The same `mu` [-] everywhere.
    Uniform { mu: f64 },
    /// Two half-planes: `mu_before` [-] behind the line through `point` [m, shape (2,)] and
    /// `mu_after` [-] past it, along the unit `normal` [-, shape (2,)] (from `normal_deg`);
    /// `s = (r - point) . normal` [m], `width` [m] > 0.
    Boundary {
        point: [f64; 2],
        normal: [f64; 2],
        mu_before: f64,
        mu_after: f64,
        width: f64,
    },
    /// A disc of `radius` [m] about `centre` [m, shape (2,)]: `mu_inside` [-] within it,
    /// `mu_outside` [-] beyond; `s = radius - |r - centre|` [m] (inside positive).
    Disc {
        centre: [f64; 2],
        radius: f64,
        mu_inside: f64,
        mu_outside: f64,
        width: f64,
    },
    /// A convex polygon of `vertices` [m, shape (n, 2), n >= 3, either orientation]:
    /// `mu_inside` [-] within it, `mu_outside` [-] beyond. `s` [m] is the smallest signed
    /// distance to the edges' lines, inside positive (the Euclidean distance to the boundary
    /// inside and beside the edges; beyond a corner, the distance past the nearer edge line).
    Polygon {
        vertices: Vec<[f64; 2]>,
        mu_inside: f64,
        mu_outside: f64,
        width: f64,
    },
    /// Samples `mu` [-] of shape (ny, nx), row-major (`mu[j * nx + i]` at
    /// `x_min + i (x_max - x_min) / (nx - 1)`, `y_min + j (y_max - y_min) / (ny - 1)`), over
    /// `extent = (x_min, x_max, y_min, y_max)` [m]; bilinear inside, the edge value beyond.
    Grid {
        mu: Vec<f64>,
        nx: usize,
        ny: usize,
        extent: [f64; 4],
    },
}

/// The table under the robot: contact `i` at world position `r_i` [m] has the friction
/// coefficient `material[i] * mu(r_i)` [-].
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub kind: SurfaceKind,
    /// Per-limb factor on the surface's coefficient (the foot's material) [-], shape (N,) for
    /// a robot of `N` limbs, or empty: 1 on every limb. Default empty.
    pub material: Vec<f64>,
}

/// `a + (b - a) (1 + tanh(s / w)) / 2`: `a` well before the edge (`s << -w`), `b` well past.
#[inline(always)]
fn step<S: Scalar>(a: f64, b: f64, s: S, w: f64) -> S {
    ((s / w).tanh() + 1.0) * (0.5 * (b - a)) + a
}

impl Surface {
    /// A surface of `kind` with material factor 1 on every limb.
    pub fn new(kind: SurfaceKind) -> Self {
        Self {
            kind,
            material: Vec::new(),
        }
    }

    /// Whether `mu` changes with position (so the Jacobian needs the position directions).
    pub fn varies(&self) -> bool {
        !matches!(self.kind, SurfaceKind::Uniform { .. })
    }

    /// The largest coefficient [-] contact `limb` meets anywhere on the surface.
    pub fn max_coefficient(&self, limb: usize) -> f64 {
        let mu = match &self.kind {
            SurfaceKind::Uniform { mu } => *mu,
            SurfaceKind::Boundary {
                mu_before,
                mu_after,
                ..
            } => mu_before.max(*mu_after),
            SurfaceKind::Disc {
                mu_inside,
                mu_outside,
                ..
            }
            | SurfaceKind::Polygon {
                mu_inside,
                mu_outside,
                ..
            } => mu_inside.max(*mu_outside),
            // Bilinear interpolation stays within its samples.
            SurfaceKind::Grid { mu, .. } => mu.iter().fold(0.0f64, |m, &v| m.max(v)),
        };
        mu * self.material_of(limb)
    }

    /// The material factor of contact `limb` [-].
    #[inline(always)]
    pub fn material_of(&self, limb: usize) -> f64 {
        self.material.get(limb).copied().unwrap_or(1.0)
    }

    /// The surface's coefficient [-] at world position `p` [m], shape (2,).
    #[inline]
    pub fn mu_at(&self, p: [f64; 2]) -> f64 {
        self.mu_of(p)
    }

    /// The coefficient [-] of contact `limb` at world position `p` [m], shape (2,).
    #[inline(always)]
    pub fn coefficient_of<S: Scalar>(&self, limb: usize, p: [S; 2]) -> S {
        self.mu_of(p) * self.material_of(limb)
    }

    /// [`Surface::mu_at`] over any [`Scalar`].
    #[inline(always)]
    pub fn mu_of<S: Scalar>(&self, p: [S; 2]) -> S {
        match &self.kind {
            SurfaceKind::Uniform { mu } => S::cst(*mu),
            SurfaceKind::Boundary {
                point,
                normal,
                mu_before,
                mu_after,
                width,
            } => {
                let s = (p[0] - point[0]) * normal[0] + (p[1] - point[1]) * normal[1];
                step(*mu_before, *mu_after, s, *width)
            }
            SurfaceKind::Disc {
                centre,
                radius,
                mu_inside,
                mu_outside,
                width,
            } => {
                let s = -(p[0] - centre[0]).hypot(p[1] - centre[1]) + *radius;
                step(*mu_outside, *mu_inside, s, *width)
            }
            SurfaceKind::Polygon {
                vertices,
                mu_inside,
                mu_outside,
                width,
            } => step(
                *mu_outside,
                *mu_inside,
                polygon_distance(vertices, p),
                *width,
            ),
            SurfaceKind::Grid { mu, nx, ny, extent } => bilinear(mu, *nx, *ny, extent, p),
        }
    }

    /// Checks every field; the error names the first one out of range (`surface.<field>`).
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        for (i, &m) in self.material.iter().enumerate() {
            require_non_negative(&format!("surface.material[{i}]"), m, "-")?;
        }
        let mu = |name: &str, v: f64| require_non_negative(&format!("surface.{name}"), v, "-");
        let width = |w: f64| require_positive("surface.width", w, "m");
        let point = |name: &str, p: &[f64; 2]| {
            require_finite(&format!("surface.{name}[0]"), p[0], "m")?;
            require_finite(&format!("surface.{name}[1]"), p[1], "m")
        };
        match &self.kind {
            SurfaceKind::Uniform { mu: m } => mu("mu", *m),
            SurfaceKind::Boundary {
                point: p,
                normal,
                mu_before,
                mu_after,
                width: w,
            } => {
                point("point", p)?;
                let length = normal[0].hypot(normal[1]);
                if !(length.is_finite() && (length - 1.0).abs() < 1e-9) {
                    return Err(InvalidParameter::new(
                        "surface.normal",
                        format!("{normal:?}"),
                        "a finite unit vector [-]",
                    ));
                }
                mu("mu_before", *mu_before)?;
                mu("mu_after", *mu_after)?;
                width(*w)
            }
            SurfaceKind::Disc {
                centre,
                radius,
                mu_inside,
                mu_outside,
                width: w,
            } => {
                point("centre", centre)?;
                require_positive("surface.radius", *radius, "m")?;
                mu("mu_inside", *mu_inside)?;
                mu("mu_outside", *mu_outside)?;
                width(*w)
            }
            SurfaceKind::Polygon {
                vertices,
                mu_inside,
                mu_outside,
                width: w,
            } => {
                validate_polygon(vertices)?;
                mu("mu_inside", *mu_inside)?;
                mu("mu_outside", *mu_outside)?;
                width(*w)
            }
            SurfaceKind::Grid {
                mu: m,
                nx,
                ny,
                extent,
            } => {
                if *nx < 2 || *ny < 2 || m.len() != nx * ny {
                    return Err(InvalidParameter::new(
                        "surface.mu",
                        format!("{} values for shape ({ny}, {nx})", m.len()),
                        "a grid of shape (ny, nx) with ny >= 2, nx >= 2 [-]",
                    ));
                }
                for &v in m {
                    mu("mu", v)?;
                }
                for (k, &e) in extent.iter().enumerate() {
                    require_finite(&format!("surface.extent[{k}]"), e, "m")?;
                }
                if !(extent[0] < extent[1] && extent[2] < extent[3]) {
                    return Err(InvalidParameter::new(
                        "surface.extent",
                        format!("{extent:?}"),
                        "(x_min, x_max, y_min, y_max) with x_min < x_max and y_min < y_max [m]",
                    ));
                }
                Ok(())
            }
        }
    }
}

/// Twice the signed area of a polygon [m^2]: positive when counter-clockwise.
fn doubled_area(vertices: &[[f64; 2]]) -> f64 {
    let n = vertices.len();
    (0..n)
        .map(|k| {
            let (a, b) = (vertices[k], vertices[(k + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum()
}

fn validate_polygon(vertices: &[[f64; 2]]) -> Result<(), InvalidParameter> {
    let n = vertices.len();
    if n < 3 {
        return Err(InvalidParameter::new(
            "surface.vertices",
            format!("{n} vertices"),
            "at least 3 vertices of a convex polygon [m]",
        ));
    }
    for (k, v) in vertices.iter().enumerate() {
        require_finite(&format!("surface.vertices[{k}][0]"), v[0], "m")?;
        require_finite(&format!("surface.vertices[{k}][1]"), v[1], "m")?;
    }
    let orientation = doubled_area(vertices).signum();
    for k in 0..n {
        let (a, b, c) = (vertices[k], vertices[(k + 1) % n], vertices[(k + 2) % n]);
        let turn = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if !(turn * orientation > 0.0) {
            return Err(InvalidParameter::new(
                "surface.vertices",
                format!("a turn of {turn} m^2 at vertex {}", (k + 1) % n),
                "a convex polygon: every turn the same way, no repeated or collinear vertices [m]",
            ));
        }
    }
    Ok(())
}

/// Smallest signed distance from `p` [m] to the lines of a convex polygon's edges [m], inside
/// positive.
#[inline(always)]
fn polygon_distance<S: Scalar>(vertices: &[[f64; 2]], p: [S; 2]) -> S {
    let n = vertices.len();
    let orientation = doubled_area(vertices).signum();
    let mut best: Option<S> = None;
    for k in 0..n {
        let (a, b) = (vertices[k], vertices[(k + 1) % n]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let scale = orientation / ex.hypot(ey);
        // Left of a counter-clockwise edge is inside.
        let s = ((p[1] - a[1]) * ex - (p[0] - a[0]) * ey) * scale;
        if best.is_none_or(|m| s.value() < m.value()) {
            best = Some(s);
        }
    }
    best.expect("validated: at least 3 vertices")
}

/// Bilinear interpolation of the (ny, nx) samples `mu` over `extent` [m] at `p` [m], the
/// coordinates clamped to the extent (so constant, with zero derivative, beyond it).
#[inline(always)]
fn bilinear<S: Scalar>(mu: &[f64], nx: usize, ny: usize, extent: &[f64; 4], p: [S; 2]) -> S {
    // Cell index and fraction along one axis of `n` samples over [lo, hi].
    let axis = |q: S, lo: f64, hi: f64, n: usize| -> (usize, S) {
        let u = (q - lo) * ((n - 1) as f64 / (hi - lo));
        let uv = u.value();
        if !(uv > 0.0) {
            (0, S::cst(0.0))
        } else if uv >= (n - 1) as f64 {
            (n - 2, S::cst(1.0))
        } else {
            // Truncation is floor here (uv > 0) and, unlike f64::floor, no library call.
            let k = (uv as usize).min(n - 2);
            (k, u - k as f64)
        }
    };
    let (i, fx) = axis(p[0], extent[0], extent[1], nx);
    let (j, fy) = axis(p[1], extent[2], extent[3], ny);
    let at = |jj: usize, ii: usize| mu[jj * nx + ii];
    let row = |jj: usize| fx * (at(jj, i + 1) - at(jj, i)) + at(jj, i);
    let (r0, r1) = (row(j), row(j + 1));
    fy * (r1 - r0) + r0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::Dual;

    fn grid() -> Surface {
        // mu = 0.1 + 0.2 i + 0.05 j on a 3 x 2 grid over x in [0, 2], y in [0, 1].
        Surface::new(SurfaceKind::Grid {
            mu: vec![0.1, 0.3, 0.5, 0.15, 0.35, 0.55],
            nx: 3,
            ny: 2,
            extent: [0.0, 2.0, 0.0, 1.0],
        })
    }

    #[test]
    fn grid_is_bilinear_inside_and_constant_beyond_the_edges() {
        let g = grid();
        assert!((g.mu_at([0.0, 0.0]) - 0.1).abs() < 1e-15);
        assert!((g.mu_at([2.0, 1.0]) - 0.55).abs() < 1e-15);
        // A bilinear grid of a bilinear function reproduces it.
        for &(x, y) in &[(0.3, 0.2), (1.0, 0.5), (1.7, 0.9), (0.999, 0.001)] {
            let exact = 0.1 + 0.2 * x + 0.05 * y;
            assert!((g.mu_at([x, y]) - exact).abs() < 1e-14, "({x}, {y})");
        }
        assert_eq!(g.mu_at([-5.0, -3.0]), g.mu_at([0.0, 0.0]));
        assert_eq!(g.mu_at([7.0, 0.5]), g.mu_at([2.0, 0.5]));
        assert_eq!(g.mu_at([1.5, 9.0]), g.mu_at([1.5, 1.0]));
        let d = g.mu_of([Dual::<2>::variable(5.0, 0), Dual::variable(-1.0, 1)]);
        assert_eq!(d.d, [0.0, 0.0], "no slope beyond the edges");
        let d = g.mu_of([Dual::<2>::variable(0.4, 0), Dual::variable(0.3, 1)]);
        assert!((d.d[0] - 0.2).abs() < 1e-14 && (d.d[1] - 0.05).abs() < 1e-14);
    }

    #[test]
    fn boundary_is_halfway_on_the_line_and_approaches_both_sides() {
        let b = Surface::new(SurfaceKind::Boundary {
            point: [1.0, 0.0],
            normal: [1.0, 0.0],
            mu_before: 0.3,
            mu_after: 0.9,
            width: 0.01,
        });
        assert!((b.mu_at([1.0, 5.0]) - 0.6).abs() < 1e-15);
        assert!((b.mu_at([0.5, 0.0]) - 0.3).abs() < 1e-12);
        assert!((b.mu_at([1.5, 0.0]) - 0.9).abs() < 1e-12);
    }

    #[test]
    fn disc_and_polygon_are_inside_positive() {
        let disc = Surface::new(SurfaceKind::Disc {
            centre: [0.0, 0.0],
            radius: 0.5,
            mu_inside: 0.2,
            mu_outside: 0.8,
            width: 0.01,
        });
        assert!((disc.mu_at([0.0, 0.1]) - 0.2).abs() < 1e-12);
        assert!((disc.mu_at([0.5, 0.0]) - 0.5).abs() < 1e-15);
        assert!((disc.mu_at([2.0, 0.0]) - 0.8).abs() < 1e-12);
        // The same unit square in both orientations.
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        for vertices in [square.to_vec(), square.iter().rev().copied().collect()] {
            let poly = Surface::new(SurfaceKind::Polygon {
                vertices,
                mu_inside: 0.2,
                mu_outside: 0.8,
                width: 0.01,
            });
            poly.validate().unwrap();
            assert!((poly.mu_at([0.5, 0.5]) - 0.2).abs() < 1e-12);
            assert!((poly.mu_at([1.0, 0.5]) - 0.5).abs() < 1e-15);
            assert!((poly.mu_at([0.5, -1.0]) - 0.8).abs() < 1e-12);
        }
    }

    #[test]
    fn validation_names_the_parameter() {
        let name = |kind: SurfaceKind| Surface::new(kind).validate().unwrap_err().name;
        assert_eq!(name(SurfaceKind::Uniform { mu: -0.1 }), "surface.mu");
        let mut g = grid();
        if let SurfaceKind::Grid { mu, .. } = &mut g.kind {
            mu[4] = f64::NAN;
        }
        assert_eq!(g.validate().unwrap_err().name, "surface.mu");
        let kind = SurfaceKind::Grid {
            mu: vec![0.1; 4],
            nx: 2,
            ny: 2,
            extent: [0.0, 1.0, 1.0, 1.0],
        };
        assert_eq!(name(kind), "surface.extent");
        let kind = SurfaceKind::Boundary {
            point: [0.0, 0.0],
            normal: [1.0, 0.0],
            mu_before: 0.3,
            mu_after: 0.9,
            width: 0.0,
        };
        assert_eq!(name(kind), "surface.width");
        let kind = SurfaceKind::Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 0.0]],
            mu_inside: 0.2,
            mu_outside: 0.8,
            width: 0.01,
        };
        assert_eq!(name(kind), "surface.vertices");
        let kind = SurfaceKind::Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 0.0], [0.2, 0.2], [0.0, 1.0]],
            mu_inside: 0.2,
            mu_outside: 0.8,
            width: 0.01,
        };
        assert_eq!(name(kind), "surface.vertices", "not convex");
        let mut s = Surface::new(SurfaceKind::Uniform { mu: 0.5 });
        s.material = vec![1.0, 1.0, -1.0];
        assert_eq!(s.validate().unwrap_err().name, "surface.material[2]");
    }
}
