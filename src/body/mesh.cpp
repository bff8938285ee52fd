#include "tumble/body/mesh.hpp"

#include <LinearMath/btConvexHullComputer.h>
#include <tiny_obj_loader.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <unordered_map>

namespace tumble {
namespace {

// Largest edge of the axis-aligned bounding box of the vertices (0 for an empty mesh).
double bounding_box_size(const std::vector<Eigen::Vector3d>& vertices) {
  if (vertices.empty()) return 0.0;
  Eigen::Vector3d lo = vertices.front();
  Eigen::Vector3d hi = vertices.front();
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return (hi - lo).maxCoeff();
}

// The number shown in messages for mesh vertex `index`.
int vertex_number(const std::vector<int>* numbers, int index) {
  return numbers != nullptr ? (*numbers)[static_cast<std::size_t>(index)] : index;
}

// check_closed with vertex numbers for messages: numbers[i] if given (the 1-based OBJ numbers),
// else the mesh index i.
void check_closed_impl(const TriangleMesh& mesh, const std::string& name,
                       const std::vector<int>* numbers) {
  const auto n = static_cast<std::int64_t>(mesh.vertices.size());
  const auto describe = [&](std::size_t t) {
    std::ostringstream s;
    s << "triangle " << t << " (vertices " << vertex_number(numbers, mesh.triangles[t][0]) << ", "
      << vertex_number(numbers, mesh.triangles[t][1]) << ", "
      << vertex_number(numbers, mesh.triangles[t][2]) << ")";
    return s.str();
  };
  if (mesh.triangles.empty()) throw MeshError(name + ": the mesh has no triangles");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (const int i : tri) {
      if (i < 0 || i >= n) {
        std::ostringstream s;
        s << name << ": triangle " << t << " refers to vertex index " << i << ", but the mesh has "
          << n << " vertices";
        throw MeshError(s.str());
      }
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) {
      throw MeshError(name + ": " + describe(t) + " repeats a vertex");
    }
  }
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite()) throw MeshError(name + ": a vertex coordinate is not finite");
  }

  // Directed edge a -> b, keyed as a * n + b.
  const auto key = [n](int a, int b) { return static_cast<std::int64_t>(a) * n + b; };
  std::unordered_map<std::int64_t, int> directed;
  directed.reserve(3 * mesh.triangles.size());
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++directed[key(tri[k], tri[(k + 1) % 3])];
  }
  const auto count = [&](int a, int b) {
    const auto it = directed.find(key(a, b));
    return it == directed.end() ? 0 : it->second;
  };
  // Report the first bad edge in triangle order, so that the message is deterministic.
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = tri[k];
      const int b = tri[(k + 1) % 3];
      const int forward = count(a, b);
      const int backward = count(b, a);
      if (forward == 1 && backward == 1) continue;
      std::ostringstream s;
      s << name << ": the mesh is not closed: the edge between vertices "
        << vertex_number(numbers, a) << " and " << vertex_number(numbers, b) << " of "
        << describe(t);
      if (forward + backward == 1) {
        s << " belongs to no other triangle (the surface has a hole)";
      } else if (forward + backward == 2) {
        s << " is traversed twice in the same direction (inconsistent triangle orientation)";
      } else {
        s << " is shared by " << forward + backward << " triangles (non-manifold edge)";
      }
      throw MeshError(s.str());
    }
  }
}

// Flips the mesh if its signed volume is negative; throws if it is degenerate.
void orient_outward(TriangleMesh& mesh, const std::string& name) {
  const double volume = signed_volume(mesh);
  const double size = bounding_box_size(mesh.vertices);
  if (!(std::abs(volume) > kDegenerateVolumeRatio * size * size * size)) {
    std::ostringstream s;
    s << name << ": the mesh encloses no volume (signed volume " << volume
      << " for a bounding box of size " << size << "): it is flat or degenerate";
    throw MeshError(s.str());
  }
  if (volume < 0.0) {
    for (auto& tri : mesh.triangles) std::swap(tri[1], tri[2]);
  }
}

// ---- OBJ vertex records ----------------------------------------------------------------------

// Parses one coordinate token strictly (the whole token must be a number).
bool parse_coordinate(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* const end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, value);
  if (ptr != end) return false;
  if (ec == std::errc::result_out_of_range) {
    // Overflow (or underflow): let strtod decide between +-inf and a tiny number.
    value = std::strtod(std::string(token).c_str(), nullptr);
    return true;
  }
  return ec == std::errc();
}

// Reads the positions of all `v` records, in file order. The records are recognised exactly as
// tinyobjloader recognises them (first non-blank character 'v' followed by a blank), so that the
// numbering agrees with its vertex indices. Lines end at \n, \r\n or \r, as in tinyobjloader.
std::vector<Eigen::Vector3d> read_vertex_records(const std::string& text, const std::string& path) {
  std::vector<Eigen::Vector3d> positions;
  std::size_t line_number = 0;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find_first_of("\r\n", begin);
    if (end == std::string::npos) end = text.size();
    ++line_number;
    std::string_view line(text.data() + begin, end - begin);
    begin = end + 1;
    if (end + 1 < text.size() && text[end] == '\r' && text[end + 1] == '\n') ++begin;

    const auto blank = [](char c) { return c == ' ' || c == '\t'; };
    std::size_t i = 0;
    while (i < line.size() && blank(line[i])) ++i;
    if (i + 1 >= line.size() || line[i] != 'v' || !blank(line[i + 1])) continue;
    i += 1;

    Eigen::Vector3d p;
    for (int axis = 0; axis < 3; ++axis) {
      while (i < line.size() && blank(line[i])) ++i;
      std::size_t j = i;
      while (j < line.size() && !blank(line[j])) ++j;
      const std::string_view token = line.substr(i, j - i);
      i = j;
      std::ostringstream s;
      s << path << ": line " << line_number << ": ";
      if (token.empty()) {
        s << "vertex record has " << axis << " coordinates, expected 3";
        throw MeshError(s.str());
      }
      if (!parse_coordinate(token, p[axis])) {
        s << "vertex coordinate '" << token << "' is not a number";
        throw MeshError(s.str());
      }
      if (!std::isfinite(p[axis])) {
        s << "vertex coordinate '" << token << "' is not finite";
        throw MeshError(s.str());
      }
    }
    positions.push_back(p);
  }
  return positions;
}

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw MeshError(path + ": cannot read: no such file");
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw MeshError(path + ": cannot read: not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  if (in) buffer << in.rdbuf();
  if (!in || in.bad()) throw MeshError(path + ": cannot read the file");
  return buffer.str();
}

std::string first_line(const std::string& message) {
  std::string s = message.substr(0, message.find('\n'));
  return s.empty() ? std::string("unknown error") : s;
}

}  // namespace

double signed_volume(const TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return 0.0;
  // Divergence theorem with tetrahedra from a reference point c (any c gives the same result for
  // a closed mesh; the centroid keeps the terms small): V = sum (a · (b × c)) / 6, a, b, c the
  // triangle's vertices relative to c.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) centre += v;
  centre /= static_cast<double>(mesh.vertices.size());
  double six_volume = 0.0;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(tri[0])] - centre;
    const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(tri[1])] - centre;
    const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(tri[2])] - centre;
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

void check_closed(const TriangleMesh& mesh, const std::string& name) {
  check_closed_impl(mesh, name, nullptr);
}

TriangleMesh load_obj(const std::string& path) {
  const std::string text = read_file(path);
  const std::vector<Eigen::Vector3d> positions = read_vertex_records(text, path);

  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromString(text, "", config)) {
    throw MeshError(path + ": malformed OBJ: " + first_line(reader.Error()));
  }
  if (reader.GetAttrib().vertices.size() != 3 * positions.size()) {
    throw MeshError(path + ": malformed OBJ: could not match the vertex records (read " +
                    std::to_string(positions.size()) + ", tinyobjloader read " +
                    std::to_string(reader.GetAttrib().vertices.size() / 3) + ")");
  }

  // Triangles with file vertex indices (0-based).
  const auto n = static_cast<int>(positions.size());
  std::vector<std::array<int, 3>> triangles;
  for (const auto& shape : reader.GetShapes()) {
    const auto& indices = shape.mesh.indices;
    if (indices.size() % 3 != 0) throw MeshError(path + ": malformed OBJ: face not triangulated");
    for (std::size_t k = 0; k < indices.size(); k += 3) {
      std::array<int, 3> tri{};
      for (std::size_t j = 0; j < 3; ++j) {
        const int i = indices[k + j].vertex_index;
        if (i < 0 || i >= n) {
          std::ostringstream s;
          s << path << ": a face refers to ";
          if (i >= 0) {
            s << "vertex " << i + 1 << ", but the file has " << n << " vertices";
          } else {
            s << "a vertex before the first one (relative index out of range)";
          }
          throw MeshError(s.str());
        }
        tri[j] = i;
      }
      triangles.push_back(tri);
    }
  }
  // tinyobjloader drops some invalid faces (e.g. quads with a bad index) with only a warning;
  // those are errors here.
  const std::string& warning = reader.Warning();
  if (warning.find("Vertex indices out of bounds") != std::string::npos ||
      warning.find("invalid vertex index") != std::string::npos) {
    throw MeshError(path + ": a face refers to a vertex that does not exist (the file has " +
                    std::to_string(positions.size()) + " vertices)");
  }
  if (warning.find("Degenerated face") != std::string::npos) {
    throw MeshError(path + ": malformed OBJ: a face has fewer than 3 vertices");
  }
  if (triangles.empty()) throw MeshError(path + ": the file has no faces");

  // The closed mesh of the referenced vertices, in file order; with `weld`, bit-identical
  // positions become one vertex.
  std::vector<bool> referenced(positions.size(), false);
  for (const auto& tri : triangles) {
    for (const int i : tri) referenced[static_cast<std::size_t>(i)] = true;
  }
  const auto build = [&](bool weld) {
    TriangleMesh mesh;
    std::vector<int> file_number;  // 1-based OBJ number of each mesh vertex, for messages
    std::vector<int> remap(positions.size(), -1);
    std::map<std::array<double, 3>, int> by_position;
    for (std::size_t i = 0; i < positions.size(); ++i) {
      if (!referenced[i]) continue;
      const Eigen::Vector3d& p = positions[i];
      const int next = static_cast<int>(mesh.vertices.size());
      const int index =
          weld ? by_position.try_emplace({p.x(), p.y(), p.z()}, next).first->second : next;
      if (index == next) {
        mesh.vertices.push_back(p);
        file_number.push_back(static_cast<int>(i) + 1);
      }
      remap[i] = index;
    }
    // A triangle that repeats a (merged) vertex has zero area and cancels out: drop it.
    for (const auto& tri : triangles) {
      const std::array<int, 3> t{remap[static_cast<std::size_t>(tri[0])],
                                 remap[static_cast<std::size_t>(tri[1])],
                                 remap[static_cast<std::size_t>(tri[2])]};
      if (t[0] != t[1] && t[1] != t[2] && t[2] != t[0]) mesh.triangles.push_back(t);
    }
    if (mesh.triangles.empty()) throw MeshError(path + ": all faces are degenerate");
    check_closed_impl(mesh, path, &file_number);
    return mesh;
  };
  // Vertices are merged only when the file as written is not closed: merging could also join
  // parts that merely touch (e.g. two boxes sharing an edge) into a non-manifold surface.
  TriangleMesh mesh;
  try {
    mesh = build(false);
  } catch (const MeshError&) {
    mesh = build(true);
  }
  orient_outward(mesh, path);
  return mesh;
}

TriangleMesh convex_hull(const std::vector<Eigen::Vector3d>& points) {
  const std::string name = "convex hull";
  if (points.size() < 4) {
    throw MeshError(name + ": needs at least 4 points, got " + std::to_string(points.size()));
  }
  if (points.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw MeshError(name + ": too many points");
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw MeshError(name + ": point " + std::to_string(i) + " is not finite");
    }
  }
  // Keep exactly degenerate input away from Bullet: find a tetrahedron spanned by the points
  // (farthest point from p0, farthest from that line, farthest from that plane).
  const double size = bounding_box_size(points);
  const double tolerance = 1e-12 * size;
  const Eigen::Vector3d& p0 = points.front();
  const auto farthest = [&](const auto& distance) {
    double best = -1.0;
    std::size_t arg = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double d = distance(points[i]);
      if (d > best) {
        best = d;
        arg = i;
      }
    }
    return std::pair{arg, best};
  };
  const auto [i1, d1] = farthest([&](const Eigen::Vector3d& p) { return (p - p0).norm(); });
  if (!(d1 > tolerance)) throw MeshError(name + ": all points coincide");
  const Eigen::Vector3d u = (points[i1] - p0) / d1;
  const auto [i2, d2] =
      farthest([&](const Eigen::Vector3d& p) { return (p - p0).cross(u).norm(); });
  if (!(d2 > tolerance)) throw MeshError(name + ": all points are collinear");
  const Eigen::Vector3d normal = u.cross(points[i2] - p0).normalized();
  const auto [i3, d3] =
      farthest([&](const Eigen::Vector3d& p) { return std::abs(normal.dot(p - p0)); });
  if (!(d3 > tolerance)) throw MeshError(name + ": all points are coplanar");

  // Bullet's hull (Preparata-Hong, O. Kniemeyer) works on quantised coordinates; only its
  // combinatorics are used, the vertices are the original points.
  static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double));
  btConvexHullComputer computer;
  computer.compute(points.front().data(), static_cast<int>(sizeof(Eigen::Vector3d)),
                   static_cast<int>(points.size()), 0.0, 0.0);

  TriangleMesh hull;
  hull.vertices.reserve(static_cast<std::size_t>(computer.vertices.size()));
  for (int i = 0; i < computer.vertices.size(); ++i) {
    hull.vertices.push_back(points[static_cast<std::size_t>(computer.original_vertex_index[i])]);
  }
  // Faces are convex planar polygons; their edges run counter-clockwise seen from outside.
  for (int f = 0; f < computer.faces.size(); ++f) {
    const btConvexHullComputer::Edge* const first = &computer.edges[computer.faces[f]];
    std::vector<int> loop;
    const btConvexHullComputer::Edge* e = first;
    do {
      loop.push_back(e->getSourceVertex());
      e = e->getNextEdgeOfFace();
    } while (e != first && loop.size() <= static_cast<std::size_t>(computer.edges.size()));
    for (std::size_t k = 1; k + 1 < loop.size(); ++k) {
      hull.triangles.push_back({loop[0], loop[k], loop[k + 1]});
    }
  }
  check_closed_impl(hull, name, nullptr);
  orient_outward(hull, name);
  return hull;
}

}  // namespace tumble
