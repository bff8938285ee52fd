// The multi-point contact set between the facing features of two shapes: the corners of the
// overlap of the two features seen along the separating direction n.
//
//   vertex of A over face of B    normal = B's face normal, p_b = foot of the vertex on B's plane
//   vertex of B over face of A    normal = -(A's face normal), p_a = foot on A's plane
//   edge of A crossing edge of B  normal = the edges' common perpendicular (pointing to A),
//                                 p_a, p_b = the closest points of the two lines
//   (two segments only) an end of one over the other segment, normal along their offset
//
// Each contact is an exact feature pair: gap = normal · (p_a - p_b) - radius is the exact signed
// distance of the two features (point to plane, line to line) at this configuration, and the same
// expression with p_a, p_b moving with their bodies is what the Newton solver differentiates
// while the set is frozen. Contacts with gap >= activation are dropped.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "collision/contact_feature.hpp"

namespace tumble {

struct WorldContact {
  Eigen::Vector3d pa;      // on A, world
  Eigen::Vector3d pb;      // on B, world
  Eigen::Vector3d normal;  // unit, from B to A
  double gap = 0.0;        // normal · (pa - pb) - radius
};

// Edge pairs whose directions are closer to parallel than this (sine of the angle) make no
// crossing contact: their common perpendicular is ill-conditioned, and a crossing of nearly
// parallel edges is a corner of the overlap polygon with an interior angle near 180°, so leaving
// it out shrinks the polygon by a sliver only.
inline constexpr double kParallelEdgeSine = 1e-3;

// Appends the contacts between feature a (of body A) and feature b (of body B); n is the unit
// separating direction from B to A, radius the sum of the rounding radii, tol a length slack
// for the inside and crossing tests.
void feature_contacts(const Feature& a, const Feature& b, const Eigen::Vector3d& n, double radius,
                      double activation, double tol, std::vector<WorldContact>& out);

// Removes, from out[begin, end), contacts that repeat an earlier one (both points within tol and
// normals within 1e-6 rad): a vertex of A sitting on a vertex of B is found from both sides.
// Of two duplicates the one with the smaller gap stays, at the earlier position.
void remove_duplicate_contacts(std::vector<WorldContact>& out, size_t begin, double tol);

}  // namespace tumble
