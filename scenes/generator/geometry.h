// Mesh primitives for the scene generator.
//
// Every primitive appends world-space triangles (CCW seen from the front, as glTF expects) to a Mesh.
// Geometry is baked in world space so every glTF node can keep an identity transform. Surfaces that a
// renderer may shade per vertex (walls, floors, cloth) are tessellated into grids so that per-vertex
// and clustered lighting have enough samples; flat pieces get separate vertices per face so the
// stored normals are exact.
//
// All arithmetic is done in double and converted to float once, in a fixed order, so the output is
// byte-identical from run to run.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace lightwire::scenegen {

struct Mesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<std::uint32_t> indices;

    std::size_t triangleCount() const { return indices.size() / 3; }
    std::uint32_t addVertex(const glm::dvec3& p, const glm::dvec3& n);
    void addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c);
    void append(const Mesh& other);
};

// A rigid placement: local (x, y, z) maps to origin + x*axisX + y*axisY + z*axisZ. The axes must be
// orthonormal and right-handed, so normals transform with the same rotation.
struct Frame {
    glm::dvec3 origin{0.0};
    glm::dvec3 axisX{1.0, 0.0, 0.0};
    glm::dvec3 axisY{0.0, 1.0, 0.0};
    glm::dvec3 axisZ{0.0, 0.0, 1.0};

    // A frame at `origin` rotated by `yawRadians` about +Y (positive = counter-clockwise seen from above).
    static Frame yawed(const glm::dvec3& origin, double yawRadians);

    glm::dvec3 point(const glm::dvec3& local) const { return origin + local.x * axisX + local.y * axisY + local.z * axisZ; }
    glm::dvec3 direction(const glm::dvec3& local) const { return local.x * axisX + local.y * axisY + local.z * axisZ; }
};

// A flat parallelogram from `corner` spanned by edges `edgeU` and `edgeV`, split into cellsU x cellsV
// quads (two triangles each). The face normal is normalize(cross(edgeU, edgeV)): choose the edge
// order so it points to the side that should be lit.
void addQuadGrid(Mesh& mesh, const glm::dvec3& corner, const glm::dvec3& edgeU, const glm::dvec3& edgeV, int cellsU,
                 int cellsV);

// Which faces of a box to emit; boxes standing on a floor drop the hidden bottom face, boxes against a
// wall can drop the face that touches it.
enum BoxFace : unsigned {
    kBoxNegX = 1u << 0,
    kBoxPosX = 1u << 1,
    kBoxNegY = 1u << 2,
    kBoxPosY = 1u << 3,
    kBoxNegZ = 1u << 4,
    kBoxPosZ = 1u << 5,
    kBoxAll = 0x3fu,
    kBoxNoBottom = kBoxAll & ~kBoxNegY,
};

// An axis-aligned box in `frame`'s local coordinates, [lo, hi], outward normals, each face subdivided
// so that no cell is larger than `maxCell` metres (at least one cell per side).
void addBox(Mesh& mesh, const Frame& frame, const glm::dvec3& lo, const glm::dvec3& hi, double maxCell,
            unsigned faces = kBoxAll);

// A truncated cone (a cylinder when radiusBottom == radiusTop) around the frame's local +Y axis, from
// y0 to y1, with smooth outward normals. `segments` around, `rings` along the height. Optional flat
// caps (the bottom cap faces -Y, the top cap +Y).
void addFrustum(Mesh& mesh, const Frame& frame, double y0, double y1, double radiusBottom, double radiusTop,
                int segments, int rings, bool capBottom, bool capTop);

// A semicircular arch block in `frame`'s local coordinates: the span runs along local x from
// -halfSpan to +halfSpan, the opening is a semicircle of `radius` centred at (0, 0) (y = 0 is the
// springing line), the block's top is at `topY` and it is `depth` thick along local z (centred on
// z = 0). Emits the two faces with the opening cut out, the curved underside (intrados) and the top.
// `segments` must be a multiple of 4 so the rectangle's corners fall on segment boundaries.
struct ArchParams {
    double halfSpan = 1.5;
    double radius = 1.2;
    double topY = 1.5;
    double depth = 0.5;
    int segments = 32;
    int radialCells = 3;
    int depthCells = 2;
};
void addArch(Mesh& mesh, const Frame& frame, const ArchParams& params);

// A hanging cloth sheet: it hangs from the frame's origin along local -Y for `length`, spans local x
// from -width/2 to +width/2, and folds along local z with a sine wave whose amplitude grows towards
// the hem (cloth pinned at the top folds less there). The front (normal side) faces local +Z.
struct ClothParams {
    double width = 2.0;
    double length = 4.0;
    int cellsU = 40;
    int cellsV = 60;
    double folds = 4.0;          // full sine periods across the width
    double amplitudeTop = 0.03;  // metres, at the rail
    double amplitudeHem = 0.12;  // metres, at the bottom edge
};
void addCloth(Mesh& mesh, const Frame& frame, const ClothParams& params);

}  // namespace lightwire::scenegen
