#include "scenes/generator/geometry.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lightwire::scenegen {

namespace {

constexpr double kPi = std::numbers::pi;

// A (cellsU+1) x (cellsV+1) vertex grid whose vertices come from `vertexAt(i, j, position, normal)`.
// Triangles are wound so their geometric normal is cross(dP/di, dP/dj); with `flip` the winding is
// reversed (for the mirrored face of a symmetric piece). Every primitive below is built on this, so
// the winding convention lives in one place.
template <typename VertexFn>
void addGrid(Mesh& mesh, int cellsU, int cellsV, bool flip, VertexFn&& vertexAt) {
    if (cellsU < 1 || cellsV < 1) {
        throw std::invalid_argument("grid needs at least one cell in each direction");
    }
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    for (int j = 0; j <= cellsV; ++j) {
        for (int i = 0; i <= cellsU; ++i) {
            glm::dvec3 p{0.0};
            glm::dvec3 n{0.0};
            vertexAt(i, j, p, n);
            mesh.addVertex(p, n);
        }
    }
    const auto row = static_cast<std::uint32_t>(cellsU + 1);
    for (int j = 0; j < cellsV; ++j) {
        for (int i = 0; i < cellsU; ++i) {
            const std::uint32_t v00 = base + static_cast<std::uint32_t>(j) * row + static_cast<std::uint32_t>(i);
            const std::uint32_t v10 = v00 + 1;
            const std::uint32_t v01 = v00 + row;
            const std::uint32_t v11 = v01 + 1;
            if (flip) {
                mesh.addTriangle(v00, v11, v10);
                mesh.addTriangle(v00, v01, v11);
            } else {
                mesh.addTriangle(v00, v10, v11);
                mesh.addTriangle(v00, v11, v01);
            }
        }
    }
}

int cellsFor(double length, double maxCell) {
    const int n = static_cast<int>(std::ceil(length / maxCell - 1e-9));
    return n < 1 ? 1 : n;
}

// Exact endpoints: t = i / n computed so that t is exactly 0 and 1 at the ends.
double fraction(int i, int n) { return static_cast<double>(i) / static_cast<double>(n); }

}  // namespace

std::uint32_t Mesh::addVertex(const glm::dvec3& p, const glm::dvec3& n) {
    const double len = glm::length(n);
    if (!(len > 0.0) || !std::isfinite(len) || !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        throw std::logic_error("degenerate vertex (zero normal or non-finite position)");
    }
    positions.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z));
    const glm::dvec3 u = n / len;
    normals.emplace_back(static_cast<float>(u.x), static_cast<float>(u.y), static_cast<float>(u.z));
    return static_cast<std::uint32_t>(positions.size() - 1);
}

void Mesh::addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    indices.push_back(a);
    indices.push_back(b);
    indices.push_back(c);
}

void Mesh::append(const Mesh& other) {
    const auto base = static_cast<std::uint32_t>(positions.size());
    positions.insert(positions.end(), other.positions.begin(), other.positions.end());
    normals.insert(normals.end(), other.normals.begin(), other.normals.end());
    for (std::uint32_t i : other.indices) {
        indices.push_back(base + i);
    }
}

Frame Frame::yawed(const glm::dvec3& origin, double yawRadians) {
    const double c = std::cos(yawRadians);
    const double s = std::sin(yawRadians);
    Frame f;
    f.origin = origin;
    // Rotation about +Y: x -> (c, 0, -s), z -> (s, 0, c); right-handed, so cross(x, y) == z still holds.
    f.axisX = {c, 0.0, -s};
    f.axisY = {0.0, 1.0, 0.0};
    f.axisZ = {s, 0.0, c};
    return f;
}

void addQuadGrid(Mesh& mesh, const glm::dvec3& corner, const glm::dvec3& edgeU, const glm::dvec3& edgeV, int cellsU,
                 int cellsV) {
    const glm::dvec3 normal = glm::normalize(glm::cross(edgeU, edgeV));
    addGrid(mesh, cellsU, cellsV, false, [&](int i, int j, glm::dvec3& p, glm::dvec3& n) {
        p = corner + edgeU * fraction(i, cellsU) + edgeV * fraction(j, cellsV);
        n = normal;
    });
}

void addBox(Mesh& mesh, const Frame& frame, const glm::dvec3& lo, const glm::dvec3& hi, double maxCell,
            unsigned faces) {
    const glm::dvec3 s = hi - lo;
    const glm::dvec3 ex{s.x, 0.0, 0.0};
    const glm::dvec3 ey{0.0, s.y, 0.0};
    const glm::dvec3 ez{0.0, 0.0, s.z};
    // Each face: corner and two edges in local space, ordered so cross(edgeU, edgeV) points outward.
    struct Face {
        unsigned bit;
        glm::dvec3 corner, u, v;
        double lenU, lenV;
    };
    const Face table[] = {
        {kBoxNegX, lo, ez, ey, s.z, s.y},                        // cross(z, y) = -x
        {kBoxPosX, {hi.x, lo.y, lo.z}, ey, ez, s.y, s.z},        // cross(y, z) = +x
        {kBoxNegY, lo, ex, ez, s.x, s.z},                        // cross(x, z) = -y
        {kBoxPosY, {lo.x, hi.y, lo.z}, ez, ex, s.z, s.x},        // cross(z, x) = +y
        {kBoxNegZ, lo, ey, ex, s.y, s.x},                        // cross(y, x) = -z
        {kBoxPosZ, {lo.x, lo.y, hi.z}, ex, ey, s.x, s.y},        // cross(x, y) = +z
    };
    for (const Face& f : table) {
        if ((faces & f.bit) == 0) {
            continue;
        }
        addQuadGrid(mesh, frame.point(f.corner), frame.direction(f.u), frame.direction(f.v), cellsFor(f.lenU, maxCell),
                    cellsFor(f.lenV, maxCell));
    }
}

void addFrustum(Mesh& mesh, const Frame& frame, double y0, double y1, double radiusBottom, double radiusTop,
                int segments, int rings, bool capBottom, bool capTop) {
    if (segments < 3) {
        throw std::invalid_argument("frustum needs at least 3 segments");
    }
    // Angle runs so that P = (r cos a, y, -r sin a); with that sign the grid winding faces outward.
    auto angle = [&](int k) { return 2.0 * kPi * fraction(k == segments ? 0 : k, segments); };
    const double dy = y1 - y0;
    const double dr = radiusTop - radiusBottom;
    addGrid(mesh, segments, rings, false, [&](int k, int j, glm::dvec3& p, glm::dvec3& n) {
        const double a = angle(k);
        const double t = fraction(j, rings);
        const double r = radiusBottom + dr * t;
        const double c = std::cos(a);
        const double s = std::sin(a);
        p = frame.point({r * c, y0 + dy * t, -r * s});
        // Smooth normal of the cone's side: perpendicular to both the tangent and the slant line.
        n = frame.direction({dy * c, -dr, -dy * s});
    });
    auto cap = [&](double y, double r, bool top) {
        const std::uint32_t centre = mesh.addVertex(frame.point({0.0, y, 0.0}), frame.direction({0.0, top ? 1.0 : -1.0, 0.0}));
        const auto first = static_cast<std::uint32_t>(mesh.positions.size());
        for (int k = 0; k < segments; ++k) {
            const double a = angle(k);
            mesh.addVertex(frame.point({r * std::cos(a), y, -r * std::sin(a)}), frame.direction({0.0, top ? 1.0 : -1.0, 0.0}));
        }
        for (int k = 0; k < segments; ++k) {
            const std::uint32_t a = first + static_cast<std::uint32_t>(k);
            const std::uint32_t b = first + static_cast<std::uint32_t>((k + 1) % segments);
            if (top) {
                mesh.addTriangle(centre, a, b);
            } else {
                mesh.addTriangle(centre, b, a);
            }
        }
    };
    if (capBottom && radiusBottom > 0.0) {
        cap(y0, radiusBottom, false);
    }
    if (capTop && radiusTop > 0.0) {
        cap(y1, radiusTop, true);
    }
}

void addArch(Mesh& mesh, const Frame& frame, const ArchParams& a) {
    if (a.segments < 4 || a.segments % 4 != 0) {
        throw std::invalid_argument("arch segments must be a positive multiple of 4");
    }
    if (!(a.radius < a.halfSpan) || !(a.topY > a.radius)) {
        throw std::invalid_argument("arch opening must fit inside its block");
    }
    const int n = a.segments;
    const int quarter = n / 4;
    // Inner point k: on the semicircle, from the left springing (angle pi) over the crown to the right.
    auto inner = [&](int k) {
        if (k == 0) return glm::dvec2{-a.radius, 0.0};
        if (k == n) return glm::dvec2{a.radius, 0.0};
        const double th = kPi * (1.0 - fraction(k, n));
        return glm::dvec2{a.radius * std::cos(th), a.radius * std::sin(th)};
    };
    // Outer point k: walks the block outline (left side up, top across, right side down). The crown
    // maps to the top's midpoint and the 45-degree points to the corners, so the quads stay fat.
    auto outer = [&](int k) {
        if (k <= quarter) return glm::dvec2{-a.halfSpan, a.topY * fraction(k, quarter)};
        if (k >= 3 * quarter) return glm::dvec2{a.halfSpan, a.topY * fraction(n - k, quarter)};
        return glm::dvec2{-a.halfSpan + 2.0 * a.halfSpan * fraction(k - quarter, 2 * quarter), a.topY};
    };
    const double hz = 0.5 * a.depth;
    // Front (+z) and back (-z) faces: the ring between the opening and the outline.
    for (int side = 0; side < 2; ++side) {
        const double z = side == 0 ? hz : -hz;
        addGrid(mesh, n, a.radialCells, side == 1, [&](int k, int m, glm::dvec3& p, glm::dvec3& nrm) {
            const glm::dvec2 q = glm::mix(inner(k), outer(k), fraction(m, a.radialCells));
            p = frame.point({q.x, q.y, z});
            nrm = frame.direction({0.0, 0.0, z > 0.0 ? 1.0 : -1.0});
        });
    }
    // Intrados: the curved underside, smooth normals pointing at the arch's centre line.
    addGrid(mesh, n, a.depthCells, false, [&](int k, int m, glm::dvec3& p, glm::dvec3& nrm) {
        const glm::dvec2 q = inner(k);
        p = frame.point({q.x, q.y, -hz + a.depth * fraction(m, a.depthCells)});
        nrm = frame.direction({-q.x, -q.y, 0.0});
    });
    // Top of the block and the two springing strips it rests on (seen from below when the capital is
    // narrower than the block).
    addQuadGrid(mesh, frame.point({-a.halfSpan, a.topY, -hz}), frame.direction({0.0, 0.0, a.depth}),
                frame.direction({2.0 * a.halfSpan, 0.0, 0.0}), a.depthCells, n / 2);
    const double strip = a.halfSpan - a.radius;
    addQuadGrid(mesh, frame.point({-a.halfSpan, 0.0, -hz}), frame.direction({strip, 0.0, 0.0}),
                frame.direction({0.0, 0.0, a.depth}), 1, a.depthCells);
    addQuadGrid(mesh, frame.point({a.radius, 0.0, -hz}), frame.direction({strip, 0.0, 0.0}),
                frame.direction({0.0, 0.0, a.depth}), 1, a.depthCells);
}

void addCloth(Mesh& mesh, const Frame& frame, const ClothParams& c) {
    const double k = 2.0 * kPi * c.folds / c.width;  // fold wave number across the width
    const double dA = c.amplitudeHem - c.amplitudeTop;
    // Rows run from the hem (j = 0) up to the rail, so the grid's winding faces local +z.
    addGrid(mesh, c.cellsU, c.cellsV, false, [&](int i, int j, glm::dvec3& p, glm::dvec3& n) {
        const double x = -0.5 * c.width + c.width * fraction(i, c.cellsU);
        const double s = 1.0 - fraction(j, c.cellsV);  // 0 at the rail, 1 at the hem
        const double amp = c.amplitudeTop + dA * s;
        const double phase = k * (x + 0.5 * c.width);
        const double z = amp * std::sin(phase);
        p = frame.point({x, -c.length * s, z});
        // Analytic normal: cross(dP/dx, dP/dy) with dP/dx = (1, 0, amp k cos), dP/dy = -dP/ds / length.
        const glm::dvec3 dPdx{1.0, 0.0, amp * k * std::cos(phase)};
        const glm::dvec3 dPdy{0.0, 1.0, -dA * std::sin(phase) / c.length};
        n = frame.direction(glm::cross(dPdx, dPdy));
    });
}

}  // namespace lightwire::scenegen
