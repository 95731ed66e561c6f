// The atrium: a courtyard hall in the spirit of Crytek Sponza, built procedurally so the repository
// only has to carry this code, not megabytes of mesh.
//
// Layout (metres, +Y up): interior x in [-15, 15], z in [-7, 7], outer walls 12 m high, open roof.
// Along both long sides (z = +-4.5) runs a two-storey arcade: a ground-floor row of columns with
// semicircular arches, a gallery slab on top, and a gallery row of smaller, twice as many columns and
// arches with a balustrade between them, under a gallery roof and parapet. Coloured drapes hang in
// front of the ground-floor arcade, pedestals with urns stand in the courtyard, crates sit in the
// aisles.
//
// The lighting is built to exercise the many-light path: a slanted sun through the open roof (so the
// aisles are lit mostly indirectly), four warm point lights under the arcades, a spot high by the west
// wall onto the central plinth, and one point light orbiting the courtyard (the dynamic light).
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <string>

#include "scenes/generator/scene_model.h"

namespace lightwire::scenegen {

namespace {

constexpr double kPi = std::numbers::pi;

// Hall extents.
constexpr double kHalfX = 15.0;
constexpr double kHalfZ = 7.0;
constexpr double kWallHeight = 12.0;
constexpr double kArcadeZ = 4.5;  // centre line of both arcades (mirrored at -z)

// Ground floor arcade: 9 free-standing columns 3 m apart, 10 arches from wall to wall.
constexpr double kGroundBay = 3.0;
constexpr double kGroundSpring = 4.0;    // arch springing line
constexpr double kGroundArchTop = 5.6;   // top of the arch blocks = underside of the gallery slab
constexpr double kGroundDepth = 0.7;     // arch block thickness across the arcade
constexpr double kSlabTop = 5.9;         // gallery walking surface

// Gallery: half the bay, so twice the columns and arches.
constexpr double kGalleryBay = 1.5;
constexpr double kGallerySpring = 8.6;
constexpr double kGalleryArchTop = 9.5;  // underside of the gallery roof
constexpr double kGalleryDepth = 0.5;
constexpr double kRoofTop = 9.8;
constexpr double kParapetTop = 10.6;

// Proportions of one column: square plinth, moulded base, shaft with slight entasis, flared capital
// and a square abacus the arches rest on.
struct ColumnStyle {
    double plinthHalf, plinthHeight;
    double baseRadius, baseHeight;
    double shaftBottomRadius, shaftTopRadius;
    double capitalRadius, capitalHeight;
    double abacusHalf, abacusHeight;
    int segments, shaftRings;
};

constexpr ColumnStyle kGroundColumn{0.4, 0.25, 0.38, 0.15, 0.30, 0.27, 0.45, 0.30, 0.45, 0.2, 48, 16};
constexpr ColumnStyle kGalleryColumn{0.225, 0.15, 0.21, 0.08, 0.16, 0.145, 0.26, 0.2, 0.3, 0.1, 32, 8};

// A column standing at `base` whose abacus top ends exactly at `springY` (where the arches start).
void addColumn(Mesh& mesh, const glm::dvec3& base, double springY, const ColumnStyle& c) {
    const Frame f = Frame::yawed(base, 0.0);
    const double top = springY - base.y;
    double y = 0.0;
    addBox(mesh, f, {-c.plinthHalf, y, -c.plinthHalf}, {c.plinthHalf, y + c.plinthHeight, c.plinthHalf}, 0.5, kBoxNoBottom);
    y += c.plinthHeight;
    addFrustum(mesh, f, y, y + c.baseHeight, c.baseRadius, c.shaftBottomRadius, c.segments, 2, false, false);
    y += c.baseHeight;
    const double shaftTop = top - c.abacusHeight - c.capitalHeight;
    addFrustum(mesh, f, y, shaftTop, c.shaftBottomRadius, c.shaftTopRadius, c.segments, c.shaftRings, false, false);
    // No top cap: the abacus box covers the capital's top completely.
    addFrustum(mesh, f, shaftTop, top - c.abacusHeight, c.shaftTopRadius, c.capitalRadius, c.segments, 3, false, false);
    addBox(mesh, f, {-c.abacusHalf, top - c.abacusHeight, -c.abacusHalf}, {c.abacusHalf, top, c.abacusHalf}, 0.5,
           kBoxAll);
}

// One bay of balustrade between x0 and x1 on the gallery edge: a foot rail, turned balusters (two
// cones meeting at the belly) and a hand rail.
void addBalustradeBay(Mesh& mesh, double x0, double x1, double z, double floorY) {
    const double railHalf = 0.1;
    addBox(mesh, Frame{}, {x0, floorY, z - railHalf}, {x1, floorY + 0.05, z + railHalf}, 0.5, kBoxNoBottom);
    addBox(mesh, Frame{}, {x0, floorY + 0.9, z - railHalf}, {x1, floorY + 1.0, z + railHalf}, 0.5, kBoxAll);
    const int count = static_cast<int>(std::floor((x1 - x0) / 0.2));
    const double step = (x1 - x0) / static_cast<double>(count);
    for (int i = 0; i < count; ++i) {
        const Frame f = Frame::yawed({x0 + step * (i + 0.5), floorY + 0.05, z}, 0.0);
        addFrustum(mesh, f, 0.0, 0.42, 0.045, 0.075, 12, 2, false, false);
        addFrustum(mesh, f, 0.42, 0.85, 0.075, 0.045, 12, 2, false, false);
    }
}

// A frame whose local +Y runs along world +X, for horizontal rods (drape rails).
Frame alongX(const glm::dvec3& origin) {
    Frame f;
    f.origin = origin;
    f.axisX = {0.0, -1.0, 0.0};
    f.axisY = {1.0, 0.0, 0.0};
    f.axisZ = {0.0, 0.0, 1.0};
    return f;
}

// A pedestal (plinth, shaft, cap) with an urn on top, built from boxes and cones.
void addPedestal(Mesh& stone, Mesh& urn, const glm::dvec3& at) {
    const Frame f = Frame::yawed(at, 0.0);
    addBox(stone, f, {-0.5, 0.0, -0.5}, {0.5, 0.2, 0.5}, 0.25, kBoxNoBottom);
    addBox(stone, f, {-0.35, 0.2, -0.35}, {0.35, 1.2, 0.35}, 0.25, kBoxNoBottom);
    addBox(stone, f, {-0.45, 1.2, -0.45}, {0.45, 1.35, 0.45}, 0.25, kBoxAll);
    addFrustum(urn, f, 1.35, 1.45, 0.12, 0.12, 32, 1, false, false);
    addFrustum(urn, f, 1.45, 1.75, 0.15, 0.3, 32, 4, false, false);
    addFrustum(urn, f, 1.75, 2.0, 0.3, 0.2, 32, 3, false, false);
    addFrustum(urn, f, 2.0, 2.08, 0.2, 0.25, 32, 1, false, true);
}

}  // namespace

Scene buildAtrium() {
    Scene s;
    s.name = "atrium";
    const int stone = s.addMaterial({"stone", {0.60, 0.56, 0.50}});
    const int marble = s.addMaterial({"column_marble", {0.66, 0.62, 0.55}});
    const int plaster = s.addMaterial({"wall_plaster", {0.70, 0.64, 0.52}});
    const int floorMat = s.addMaterial({"floor_tiles", {0.42, 0.38, 0.33}});
    const int wood = s.addMaterial({"wood", {0.40, 0.26, 0.15}});
    const int terracotta = s.addMaterial({"terracotta", {0.58, 0.30, 0.18}});
    const int drapes[4] = {
        s.addMaterial({"drape_red", {0.65, 0.08, 0.06}, {0.0, 0.0, 0.0}, true}),
        s.addMaterial({"drape_green", {0.10, 0.42, 0.12}, {0.0, 0.0, 0.0}, true}),
        s.addMaterial({"drape_blue", {0.08, 0.14, 0.55}, {0.0, 0.0, 0.0}, true}),
        s.addMaterial({"drape_yellow", {0.72, 0.58, 0.12}, {0.0, 0.0, 0.0}, true}),
    };

    // Floor and outer walls: 0.5 m grids, normals facing into the hall.
    addQuadGrid(s.addObject("floor", floorMat).mesh, {-kHalfX, 0.0, -kHalfZ}, {0.0, 0.0, 2.0 * kHalfZ},
                {2.0 * kHalfX, 0.0, 0.0}, 28, 60);
    {
        Mesh& walls = s.addObject("outer_walls", plaster).mesh;
        const glm::dvec3 up{0.0, kWallHeight, 0.0};
        addQuadGrid(walls, {-kHalfX, 0.0, -kHalfZ}, {2.0 * kHalfX, 0.0, 0.0}, up, 60, 24);  // south, faces +z
        addQuadGrid(walls, {kHalfX, 0.0, kHalfZ}, {-2.0 * kHalfX, 0.0, 0.0}, up, 60, 24);   // north, faces -z
        addQuadGrid(walls, {-kHalfX, 0.0, kHalfZ}, {0.0, 0.0, -2.0 * kHalfZ}, up, 28, 24);  // west, faces +x
        addQuadGrid(walls, {kHalfX, 0.0, -kHalfZ}, {0.0, 0.0, 2.0 * kHalfZ}, up, 28, 24);   // east, faces -x
    }

    Mesh& columns = s.addObject("arcade_columns", marble).mesh;
    Mesh& arches = s.addObject("arcade_arches", stone).mesh;
    Mesh& galleryColumns = s.addObject("gallery_columns", marble).mesh;
    Mesh& galleryArches = s.addObject("gallery_arches", stone).mesh;
    Mesh& slabs = s.addObject("gallery_slabs", stone).mesh;
    Mesh& balustrade = s.addObject("balustrade", stone).mesh;

    const ArchParams groundArch{kGroundBay / 2.0, 1.0, kGroundArchTop - kGroundSpring, kGroundDepth, 48, 4, 3};
    const ArchParams galleryArch{kGalleryBay / 2.0, 0.45, kGalleryArchTop - kGallerySpring, kGalleryDepth, 32, 3, 2};
    const int groundBays = static_cast<int>(std::lround(2.0 * kHalfX / kGroundBay));
    const int galleryBays = static_cast<int>(std::lround(2.0 * kHalfX / kGalleryBay));

    for (int side = 0; side < 2; ++side) {
        const double zc = side == 0 ? kArcadeZ : -kArcadeZ;
        // The arcade's courtyard face and the outer wall bound the slabs across the aisle.
        const double zLo = side == 0 ? kArcadeZ - kGroundDepth / 2.0 : -kHalfZ;
        const double zHi = side == 0 ? kHalfZ : -kArcadeZ + kGroundDepth / 2.0;

        // Ground floor: columns at interior bay boundaries, arches on every bay. At the end walls the
        // outermost arches rest on engaged pilasters instead of columns.
        for (int k = 1; k < groundBays; ++k) {
            addColumn(columns, {-kHalfX + kGroundBay * k, 0.0, zc}, kGroundSpring, kGroundColumn);
        }
        for (int k = 0; k < groundBays; ++k) {
            addArch(arches, Frame::yawed({-kHalfX + kGroundBay * (k + 0.5), kGroundSpring, zc}, 0.0), groundArch);
        }
        for (double sx : {-1.0, 1.0}) {
            const double x0 = sx < 0.0 ? -kHalfX : kHalfX - 0.5;
            addBox(arches, Frame{}, {x0, 0.0, zc - kGroundDepth / 2.0}, {x0 + 0.5, kGroundSpring, zc + kGroundDepth / 2.0},
                   0.5, kBoxNoBottom);
        }

        // Gallery floor slab over the aisle (its underside is the aisle ceiling).
        addBox(slabs, Frame{}, {-kHalfX, kGroundArchTop, zLo}, {kHalfX, kSlabTop, zHi}, 0.5, kBoxAll);

        // Gallery: columns, arches, pilasters, balustrade between the column plinths.
        for (int k = 1; k < galleryBays; ++k) {
            addColumn(galleryColumns, {-kHalfX + kGalleryBay * k, kSlabTop, zc}, kGallerySpring, kGalleryColumn);
        }
        for (int k = 0; k < galleryBays; ++k) {
            addArch(galleryArches, Frame::yawed({-kHalfX + kGalleryBay * (k + 0.5), kGallerySpring, zc}, 0.0), galleryArch);
            const double x0 = -kHalfX + kGalleryBay * k + (k == 0 ? 0.3 : kGalleryColumn.plinthHalf);
            const double x1 = -kHalfX + kGalleryBay * (k + 1) - (k == galleryBays - 1 ? 0.3 : kGalleryColumn.plinthHalf);
            addBalustradeBay(balustrade, x0, x1, zc, kSlabTop);
        }
        for (double sx : {-1.0, 1.0}) {
            const double x0 = sx < 0.0 ? -kHalfX : kHalfX - 0.3;
            addBox(galleryArches, Frame{}, {x0, kSlabTop, zc - kGalleryDepth / 2.0},
                   {x0 + 0.3, kGallerySpring, zc + kGalleryDepth / 2.0}, 0.5, kBoxNoBottom);
        }

        // Gallery roof and the parapet above the arcade line.
        addBox(slabs, Frame{}, {-kHalfX, kGalleryArchTop, zLo}, {kHalfX, kRoofTop, zHi}, 0.5, kBoxAll);
        addBox(slabs, Frame{}, {-kHalfX, kRoofTop, zc - kGroundDepth / 2.0}, {kHalfX, kParapetTop, zc + kGroundDepth / 2.0},
               0.5, kBoxNoBottom);
    }

    // Drapes: hung from rods just in front of the ground-floor arches, facing the courtyard, in
    // alternating bays on both sides. Fold count and depth vary per drape so they do not look cloned.
    {
        Mesh& rods = s.addObject("drape_rods", wood).mesh;
        const int bays[4] = {1, 3, 6, 8};
        int index = 0;
        for (int side = 0; side < 2; ++side) {
            const double zFace = side == 0 ? kArcadeZ - kGroundDepth / 2.0 - 0.35 : -kArcadeZ + kGroundDepth / 2.0 + 0.35;
            const double zArchFace = side == 0 ? kArcadeZ - kGroundDepth / 2.0 : -kArcadeZ + kGroundDepth / 2.0;
            for (int b : bays) {
                const double x = -kHalfX + kGroundBay * (b + 0.5);
                const double topY = kGroundArchTop - 0.15;
                ClothParams cloth;
                cloth.width = 2.2;
                cloth.length = 4.0 + 0.25 * (index % 3);
                cloth.cellsU = 44;
                cloth.cellsV = 80;
                cloth.folds = 4.0 + static_cast<double>(index % 3);
                cloth.amplitudeTop = 0.04;
                cloth.amplitudeHem = 0.12 + 0.02 * (index % 2);
                // side 0 hangs at +z and must face -z (towards the courtyard): turn it half a circle.
                addCloth(s.addObject("drape_" + std::to_string(index), drapes[index % 4]).mesh,
                         Frame::yawed({x, topY, zFace}, side == 0 ? kPi : 0.0), cloth);
                const double rodY = topY + 0.03;
                addFrustum(rods, alongX({x - 1.25, rodY, zFace}), 0.0, 2.5, 0.03, 0.03, 12, 1, true, true);
                // Two brackets carry the rod back to the arch face, so it is not floating.
                for (double bx : {x - 1.2, x + 1.2}) {
                    addBox(rods, Frame{}, {bx - 0.02, rodY - 0.02, std::min(zFace, zArchFace)},
                           {bx + 0.02, rodY + 0.02, std::max(zFace, zArchFace)}, 0.5, kBoxAll);
                }
                ++index;
            }
        }
    }

    // Courtyard furniture: pedestals with urns in two pairs, a round central plinth, and
    // crates in the aisles (turned a little, so not everything is axis-aligned).
    {
        Mesh& pedestals = s.addObject("pedestals", stone).mesh;
        Mesh& urns = s.addObject("urns", terracotta).mesh;
        // Off the centre line, so the view down the hall stays open.
        for (double x : {-8.0, 8.0}) {
            for (double z : {-2.5, 2.5}) {
                addPedestal(pedestals, urns, {x, 0.0, z});
            }
        }
        const Frame centre = Frame::yawed({0.0, 0.0, 0.0}, 0.0);
        addFrustum(pedestals, centre, 0.0, 0.45, 1.6, 1.6, 64, 2, false, true);
        addFrustum(pedestals, centre, 0.45, 1.5, 0.5, 0.4, 48, 6, false, true);

        Mesh& crates = s.addObject("crates", wood).mesh;
        struct Crate {
            glm::dvec3 at;
            double yaw, half, height;
        };
        const Crate list[] = {
            {{-13.2, 0.0, 5.9}, 0.2, 0.45, 0.9},  {{-12.3, 0.0, 6.2}, -0.35, 0.3, 0.6},
            {{-13.0, 0.9, 5.9}, 0.5, 0.3, 0.6},   {{12.8, 0.0, -5.8}, -0.15, 0.5, 1.0},
            {{11.7, 0.0, -6.1}, 0.4, 0.35, 0.7},  {{2.0, 0.0, 6.0}, 0.1, 0.4, 0.8},
            {{-1.5, 0.0, -6.2}, -0.25, 0.4, 0.8}, {{-0.4, 0.0, -5.6}, 0.6, 0.25, 0.5},
        };
        for (const Crate& c : list) {
            addBox(crates, Frame::yawed(c.at, c.yaw), {-c.half, 0.0, -c.half}, {c.half, c.height, c.half}, 0.25,
                   kBoxNoBottom);
        }
    }

    // Lights. Ranges are where each light's windowed falloff reaches zero; the directional range is
    // required by lightwire's model but ignored for shading.
    {
        Light sun;
        sun.name = "sun";
        sun.type = LightType::Directional;
        sun.color = {1.0, 0.93, 0.8};
        sun.intensity = 3.0;
        sun.range = 100.0;
        sun.position = {0.0, 20.0, 0.0};
        sun.direction = {0.4, -1.0, 0.3};
        s.lights.push_back(sun);

        const char* names[4] = {"arcade_north_west", "arcade_north_east", "arcade_south_west", "arcade_south_east"};
        for (int i = 0; i < 4; ++i) {
            Light l;
            l.name = names[i];
            l.type = LightType::Point;
            l.color = {1.0, 0.72, 0.45};
            l.intensity = 4.0;
            l.range = 9.0;
            // Mid-bay and mid-aisle, below the gallery slab: lights the aisle, the arch undersides and
            // the drapes' backs.
            l.position = {(i % 2 == 0) ? -7.5 : 7.5, 3.0, (i < 2) ? 5.8 : -5.8};
            s.lights.push_back(l);
        }

        Light stage;
        stage.name = "stage";
        stage.type = LightType::Spot;
        stage.color = {0.9, 0.95, 1.0};
        stage.intensity = 120.0;
        stage.range = 25.0;
        stage.position = {-13.0, 9.0, 0.0};
        stage.direction = glm::dvec3{0.0, 0.75, 0.0} - stage.position;  // onto the central plinth
        stage.innerConeAngle = 0.25;
        stage.outerConeAngle = 0.4;
        s.lights.push_back(stage);

        // The dynamic light: orbits the courtyard at 3 m, well inside the pedestals and above
        // the central plinth. Its node sits at the orbit's t = 0 point.
        OrbitAnimation orbit{"wisp", {0.0, 3.0, 0.0}, 3.5, 20.0};
        Light wisp;
        wisp.name = orbit.light;
        wisp.type = LightType::Point;
        wisp.color = {0.6, 0.8, 1.0};
        wisp.intensity = 3.0;
        wisp.range = 8.0;
        wisp.position = orbit.center + glm::dvec3{orbit.radius, 0.0, 0.0};
        s.lights.push_back(wisp);
        s.animations.push_back(orbit);
    }

    s.camera.position = {-13.5, 1.7, 0.0};
    s.camera.target = {10.0, 3.5, 0.0};
    s.camera.yfovDegrees = 60.0;
    s.camera.znear = 0.05;
    s.camera.zfar = 100.0;

    // A 20 s flythrough: down the courtyard, a look up at the north gallery, and back.
    s.cameraPaths.push_back({"flythrough",
                             {
                                 {0.0, {-13.5, 1.7, 0.0}, {10.0, 3.5, 0.0}},
                                 {5.0, {-7.0, 2.0, -2.5}, {5.0, 3.0, 2.0}},
                                 {10.0, {0.0, 4.0, -3.0}, {0.0, 6.5, 6.0}},
                                 {15.0, {7.0, 2.0, 2.5}, {-5.0, 2.5, -2.0}},
                                 {20.0, {13.0, 1.7, 0.0}, {-10.0, 3.5, 0.0}},
                             }});
    return s;
}

}  // namespace lightwire::scenegen
