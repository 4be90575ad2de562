//! Solid shapes of the world in f64 world coordinates: axis-aligned boxes and axis-aligned
//! cylinders, with the point-containment and distance queries the world and its tests need.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// The low corner.
    pub min: Point3<f64>,
    /// The high corner.
    pub max: Point3<f64>,
}

impl Aabb {
    /// A box from its corners (any order per axis).
    pub fn new(a: Point3<f64>, b: Point3<f64>) -> Self {
        Self {
            min: a.inf(&b),
            max: a.sup(&b),
        }
    }

    /// A box from its centre and full size.
    pub fn from_center_size(center: Point3<f64>, size: Vector3<f64>) -> Self {
        Self {
            min: center - size / 2.0,
            max: center + size / 2.0,
        }
    }

    /// The centre.
    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }

    /// The full size along each axis.
    pub fn size(&self) -> Vector3<f64> {
        self.max - self.min
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// The Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        let mut d2 = 0.0;
        for i in 0..3 {
            let e = (self.min[i] - p[i]).max(p[i] - self.max[i]).max(0.0);
            d2 += e * e;
        }
        d2.sqrt()
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: self.min.inf(&other.min),
            max: self.max.sup(&other.max),
        }
    }
}

/// The axis of an axis-aligned cylinder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    /// Along world y (the horizontal pipes).
    Y,
    /// Along world z (posts, vertical pipes).
    Z,
}

/// A solid cylinder whose axis is parallel to world y or z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    /// The axis direction.
    pub axis: Axis,
    /// The centre of the axis segment.
    pub center: Point3<f64>,
    /// The radius.
    pub radius: f64,
    /// Half the length along the axis.
    pub half_length: f64,
}

impl Cylinder {
    /// The axis index (1 for y, 2 for z) and the two radial indices.
    pub fn axes(&self) -> (usize, usize, usize) {
        match self.axis {
            Axis::Y => (1, 0, 2),
            Axis::Z => (2, 0, 1),
        }
    }

    /// The bounding box.
    pub fn aabb(&self) -> Aabb {
        let (a, r0, r1) = self.axes();
        let mut h = Vector3::zeros();
        h[a] = self.half_length;
        h[r0] = self.radius;
        h[r1] = self.radius;
        Aabb {
            min: self.center - h,
            max: self.center + h,
        }
    }

    /// The Euclidean distance from `p` to the solid cylinder (0 inside).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        let (a, r0, r1) = self.axes();
        let d = p - self.center;
        let radial = (d[r0].hypot(d[r1]) - self.radius).max(0.0);
        let along = (d[a].abs() - self.half_length).max(0.0);
        radial.hypot(along)
    }
}

/// A solid shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// An axis-aligned box.
    Box(Aabb),
    /// An axis-aligned cylinder.
    Cylinder(Cylinder),
}

impl Shape {
    /// The bounding box.
    pub fn aabb(&self) -> Aabb {
        match self {
            Shape::Box(b) => *b,
            Shape::Cylinder(c) => c.aabb(),
        }
    }

    /// The Euclidean distance from `p` to the solid (0 inside).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        match self {
            Shape::Box(b) => b.distance(p),
            Shape::Cylinder(c) => c.distance(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_distance_is_zero_inside_and_euclidean_outside() {
        let b = Aabb::new(Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 2.0, 3.0));
        assert_eq!(b.distance(&Point3::new(0.5, 1.0, 1.0)), 0.0);
        assert!((b.distance(&Point3::new(2.0, 3.0, 1.0)) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn cylinder_distance_radial_and_axial() {
        let c = Cylinder {
            axis: Axis::Z,
            center: Point3::new(0.0, 0.0, 1.0),
            radius: 0.1,
            half_length: 1.0,
        };
        assert_eq!(c.distance(&Point3::new(0.05, 0.0, 1.5)), 0.0);
        assert!((c.distance(&Point3::new(1.1, 0.0, 1.0)) - 1.0).abs() < 1e-12);
        assert!((c.distance(&Point3::new(0.0, 0.0, 3.0)) - 1.0).abs() < 1e-12);
        let aabb = c.aabb();
        assert_eq!(aabb.min, Point3::new(-0.1, -0.1, 0.0));
    }
}
