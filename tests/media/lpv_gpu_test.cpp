// GPU tests of client/media/lpv (thesis §3.2, Paper III: multiple scattering from a light propagation
// volume) on a headless GL 4.5 core context (Mesa llvmpipe in CI): 16^3 volumes, 96 x 72 images.
// Properties of the propagation (no gain, stiff media stay bounded where the naive step does not, the
// diffusion limit of a point source, blockers that stop a closed object once, a thin medium's fluence
// that does not grow as the grid is refined) and the rendered multiple scattering against the volumetric path
// tracer (server/reference/media_path_tracer). LW_MEDIA_TEST_OUT=dir writes the images as PNG + PFM.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>

#include "client/gl/egl_context.h"
#include "client/gl/render_target.h"
#include "client/media/lpv.h"
#include "client/media/volumetric_renderer.h"
#include "server/embree_scene.h"
#include "server/reference/media_path_tracer.h"
#include "shared/image.h"
#include "shared/medium.h"
#include "shared/scene.h"
#include "tests/support/headless_gl45.h"
#include "tests/support/image_compare.h"
#include "tests/support/test_geometry.h"
#include "tests/support/test_image_dump.h"

namespace lw::media {
namespace {

using lw::test::allFinite;
using lw::test::total;
using lw::test::relativeL1;
using lw::test::blockMeans;

constexpr int kWidth = 96;
constexpr int kHeight = 72;
const uint32_t MediaPathSettingsDefaultEvents = reference::MediaPathSettings{}.maxScatterEvents;

gl::EglContext* context() { return lw::test::headlessGl45(); }

using test::dump;

// An empty cube of medium, `sizeMeters` on a side (the LPV covers the bounds; no geometry blocks).
Scene mediumCube(float sizeMeters, const glm::vec3& absorption, const glm::vec3& scattering) {
    Scene s;
    s.name = "medium-cube";
    s.medium = Medium{absorption, scattering, 0.0f};
    s.bounds.extend(glm::vec3(0.0f));
    s.bounds.extend(glm::vec3(sizeMeters));
    return s;
}

// mediumCube(16) with a wall across it at x = wallX (a single-sided sheet, wider than the cube, so
// that its edges lie outside the grid); the bounds stay the cube's.
Scene walledCube(float wallX, const glm::vec3& absorption, const glm::vec3& scattering) {
    Scene s = mediumCube(16.0f, absorption, scattering);
    lw::test::addQuad(s, {wallX, -1.0f, -1.0f}, {0.0f, 18.0f, 0.0f}, {0.0f, 0.0f, 18.0f});
    s.bounds = Bounds{};
    s.bounds.extend(glm::vec3(0.0f));
    s.bounds.extend(glm::vec3(16.0f));
    return s;
}

double band0Sum(const std::vector<glm::vec4>& v, bool absolute) {
    double s = 0.0;
    for (const glm::vec4& t : v) s += absolute ? std::abs(double(t.x)) : double(t.x);
    return s;
}

bool allFinite(const std::vector<glm::vec4>& v) {
    for (const glm::vec4& t : v)
        if (!std::isfinite(t.x) || !std::isfinite(t.y) || !std::isfinite(t.z) || !std::isfinite(t.w)) return false;
    return true;
}

using lw::test::addQuad;

// A closed 6 x 4 x 6 m room full of medium (optical thickness ~1.5-3 across), a spot light under the
// ceiling aiming down past a 1.4 m plate that shadows part of its cone, the camera in a corner.
Scene roomScene() {
    Scene s;
    s.name = "lpv-room";
    s.materials.push_back(Material{});
    const float w = 3.0f, h = 4.0f;
    addQuad(s, {-w, 0, -w}, {0, 0, 2 * w}, {2 * w, 0, 0});  // floor
    addQuad(s, {-w, h, -w}, {2 * w, 0, 0}, {0, 0, 2 * w});  // ceiling
    addQuad(s, {-w, 0, -w}, {2 * w, 0, 0}, {0, h, 0});      // walls
    addQuad(s, {-w, 0, w}, {0, h, 0}, {2 * w, 0, 0});
    addQuad(s, {-w, 0, -w}, {0, h, 0}, {0, 0, 2 * w});
    addQuad(s, {w, 0, -w}, {0, 0, 2 * w}, {0, h, 0});
    addQuad(s, {0.2f, 2.2f, -0.7f}, {0, 0, 1.4f}, {1.4f, 0, 0});  // plate
    SceneLight sl;
    sl.name = "spot";
    sl.castsVolumetricShadows = true;
    sl.light.type = LightType::Spot;
    sl.light.position = {0.3f, 3.7f, 0.0f};
    sl.light.direction = {0.0f, -1.0f, 0.0f};
    sl.light.intensity = glm::vec3(60.0f, 50.0f, 40.0f);
    sl.light.rangeMeters = 10.0f;
    sl.light.cosOuter = std::cos(0.6f);
    sl.light.cosInner = std::cos(0.55f);
    s.lights.push_back(sl);
    s.medium = Medium{glm::vec3(0.05f), glm::vec3(0.45f, 0.35f, 0.25f), 0.0f};
    s.camera.position = {2.7f, 1.8f, 2.7f};
    s.camera.target = {-0.5f, 1.6f, -0.5f};
    s.camera.yfovRadians = 1.2f;
    return s;
}

class LpvGpu : public ::testing::Test {
protected:
    void SetUp() override {
        if (!context()) GTEST_SKIP() << "no GL 4.5 core context";
    }
};

TEST_F(LpvGpu, SceneDecidesWhatIsAllocated) {
    Scene s = mediumCube(4.0f, glm::vec3(0.1f), glm::vec3(0.1f));
    s.medium.reset();
    std::string error;
    EXPECT_EQ(LightPropagationVolume::create(s, LpvSettings{}, error), nullptr);
    EXPECT_TRUE(error.empty()) << error;
    s.medium = Medium{glm::vec3(0.1f), glm::vec3(0.1f), 0.0f};
    LpvSettings bad;
    bad.resolution = 1;
    EXPECT_EQ(LightPropagationVolume::create(s, bad, error), nullptr);
    EXPECT_FALSE(error.empty());
    LpvSettings settings;
    settings.resolution = 16;
    auto lpv = LightPropagationVolume::create(s, settings, error);
    ASSERT_NE(lpv, nullptr) << error;
    EXPECT_EQ(lpv->dims(), glm::ivec3(16));
    EXPECT_GT(lpv->gpuBytes(), 0u);
}

TEST_F(LpvGpu, GridTakesInTheViewpoints) {
    // The medium fills space and the gather marches view rays from the eye (thesis §3): a camera, or a
    // camera path's key, outside the geometry (the Cornell box seen through its open front) lies inside
    // the grid, so the medium between it and the geometry carries the light that leaves the geometry.
    Scene s = mediumCube(2.0f, glm::vec3(0.1f), glm::vec3(0.4f));
    s.camera.position = {1.0f, 1.0f, 4.9f};
    s.cameraPaths["orbit"] = {CameraKey{0.0f, {-1.5f, 0.5f, 1.0f}, {1.0f, 1.0f, 1.0f}}};
    LpvSettings settings;
    settings.resolution = 16;
    std::string error;
    auto lpv = LightPropagationVolume::create(s, settings, error);
    ASSERT_NE(lpv, nullptr) << error;
    const glm::vec3 lo = lpv->origin(), hi = lpv->origin() + glm::vec3(lpv->dims()) * lpv->cellSize();
    for (const glm::vec3& p : {s.camera.position, s.cameraPaths["orbit"][0].position, glm::vec3(0.0f), glm::vec3(2.0f)}) {
        EXPECT_TRUE(glm::all(glm::lessThanEqual(lo, p + 1e-4f)) && glm::all(glm::lessThanEqual(p, hi + 1e-4f)))
            << p.x << " " << p.y << " " << p.z;
    }
    // The longest side (z: 0 .. 4.9 m) sets the cell size.
    EXPECT_NEAR(lpv->cellSize(), 4.9f / 16.0f, 1e-5f);
}

TEST_F(LpvGpu, FaceConstantsPartitionTheSphere) {
    // Six faces of band 0 are the whole sphere's 2 sqrt(pi); the cosine over one face lies between the
    // cosine-weighted hemisphere (pi) and the cone of equal solid angle (pi sin^2 of its half angle).
    const LpvFaceConstants k = lpvFaceConstants();
    EXPECT_NEAR(6.0 * k.a, 2.0 * std::sqrt(std::numbers::pi), 1e-5);
    const double cosIntegral = k.b / std::sqrt(3.0 / (4.0 * std::numbers::pi));
    const double coneHalfAngle = std::acos(1.0 - 2.0 / 6.0);  // solid angle 4 pi / 6
    EXPECT_LT(cosIntegral, std::numbers::pi * std::sin(coneHalfAngle) * std::sin(coneHalfAngle));
    EXPECT_GT(cosIntegral, 0.9 * std::numbers::pi * std::sin(coneHalfAngle) * std::sin(coneHalfAngle));
}

TEST_F(LpvGpu, StreamRateGivesTheDiffusionCoefficient) {
    // The step's diffusion coefficient s / 6 + s^2 K / 3 (cells^2 per step, K = k1 / (1 - k1)) equals
    // the diffusion limit's 1 / (3 beta h) wherever s < 1; thin cells stream everything, stiff ones
    // approach the lattice random walk's 2 / (beta h).
    for (double betaH : {0.05, 0.5, 1.0, 2.0, 4.0, 8.0}) {
        const double k1 = std::exp(-betaH), K = k1 / (1.0 - k1), s = lpvStreamRate(betaH, k1);
        ASSERT_GT(s, 0.0);
        ASSERT_LE(s, 1.0);
        const double d = s / 6.0 + s * s * K / 3.0, target = 1.0 / (3.0 * betaH);
        if (s < 1.0) EXPECT_NEAR(d, target, 1e-9 * target) << "beta h " << betaH;
        else EXPECT_GE(d, target * (1.0 - 1e-9)) << "beta h " << betaH;
    }
    EXPECT_NEAR(lpvStreamRate(0.05, std::exp(-0.05)), 1.0, 1e-3);
    EXPECT_NEAR(lpvStreamRate(8.0, std::exp(-8.0)) * 8.0 / 2.0, 1.0, 0.01);
}

TEST_F(LpvGpu, PropagationNeverGainsEnergy) {
    LpvSettings settings;
    settings.resolution = 16;
    std::string error;
    // Vacuum (no medium coefficients): energy is conserved exactly until it reaches the border.
    {
        auto lpv = LightPropagationVolume::create(mediumCube(16.0f, glm::vec3(0.0f), glm::vec3(0.0f)), settings, error);
        ASSERT_NE(lpv, nullptr) << error;
        lpv->seedPoint(glm::vec3(8.5f), glm::vec3(1.0f, 2.0f, 3.0f));
        const double e0 = band0Sum(lpv->readState(), false);
        for (int step = 0; step < 6; ++step) {
            lpv->propagate(1);
            EXPECT_NEAR(band0Sum(lpv->readState(), false), e0, 1e-5 * e0) << "step " << step;
        }
    }
    // Purely absorbing: every step loses at least the absorbed exp(-sigma_a h) share, never gains, and
    // nothing goes negative (a positive scheme).
    for (float sigmaA : {0.1f, 3.0f}) {
        auto lpv = LightPropagationVolume::create(mediumCube(16.0f, glm::vec3(sigmaA), glm::vec3(0.0f)), settings, error);
        ASSERT_NE(lpv, nullptr) << error;
        lpv->seedPoint(glm::vec3(8.5f), glm::vec3(1.0f));
        lpv->seedPoint(glm::vec3(2.5f, 13.5f, 7.5f), glm::vec3(0.5f));
        double previous = band0Sum(lpv->readState(), false);
        for (int step = 0; step < 24; ++step) {
            lpv->propagate(1);
            const std::vector<glm::vec4> state = lpv->readState();
            const double e = band0Sum(state, false);
            EXPECT_LE(e, previous * std::exp(-double(sigmaA)) * (1.0 + 1e-5)) << "sigma_a " << sigmaA << ", step " << step;
            EXPECT_NEAR(band0Sum(state, true), e, 1e-6 * previous) << "negative band 0";
            previous = e;
        }
    }
}

TEST_F(LpvGpu, WallVoxelisedIntoFacesBlocksTheFlux) {
    // A wall across the whole cube at x = 8.7 m goes to the nearest faces, those between cells 8 and 9
    // (x = 9 m): they are covered to the voxeliser's ~2 %, the others untouched, and light seeded on
    // one side hardly reaches the other, while without the wall a good part of it does.
    Scene s = walledCube(8.7f, glm::vec3(0.01f), glm::vec3(0.1f));
    LpvSettings settings;
    settings.resolution = 16;
    std::string error;
    auto walled = LightPropagationVolume::create(s, settings, error);
    ASSERT_NE(walled, nullptr) << error;
    // A single-sided sheet blocks the light crossing it either way (its back has no front to pair with).
    for (int direction : {0, 1}) {
        const std::vector<glm::vec4> occ = walled->readOcclusion(direction);
        double covered = 0.0;
        for (int z = 0; z < 16; ++z)
            for (int y = 0; y < 16; ++y) {
                EXPECT_NEAR(occ[(size_t(z) * 16 + y) * 16 + 8].x, 1.0f, 0.03f) << y << " " << z << " direction " << direction;
                for (int x = 0; x < 16; ++x)
                    covered += double(occ[(size_t(z) * 16 + y) * 16 + x].x) + occ[(size_t(z) * 16 + y) * 16 + x].y +
                               occ[(size_t(z) * 16 + y) * 16 + x].z;
            }
        EXPECT_NEAR(covered, 256.0, 256.0 * 0.02);  // the 16 x 16 faces of x = 8|9 and nothing else
    }
    s.meshes.clear();
    auto open = LightPropagationVolume::create(s, settings, error);
    ASSERT_NE(open, nullptr) << error;
    for (LightPropagationVolume* v : {walled.get(), open.get()}) {
        v->seedPoint(glm::vec3(5.5f, 8.5f, 8.5f), glm::vec3(1.0f));
        v->propagate(20);
    }
    const std::vector<glm::vec4> a = walled->readAccumulated(), b = open->readAccumulated();
    double beyondWalled = 0.0, beyondOpen = 0.0, nearWalled = 0.0, nearOpen = 0.0;
    for (int z = 0; z < 16; ++z)
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) {
                const glm::ivec3 c(x, y, z);
                (x >= 9 ? beyondWalled : nearWalled) += walled->fluence(a, c, 0);
                (x >= 9 ? beyondOpen : nearOpen) += open->fluence(b, c, 0);
            }
    std::printf("beyond the wall / before it: %.4f with the wall, %.4f without\n", beyondWalled / nearWalled, beyondOpen / nearOpen);
    EXPECT_GT(beyondOpen, 0.05 * nearOpen);
    EXPECT_LT(beyondWalled, 0.02 * beyondOpen);
    EXPECT_LE(nearWalled, nearOpen);  // blockers absorb (the bounce is the RSM seed's): they never add light
}

TEST_F(LpvGpu, WallTakesThePartialCurrentOfAnIsotropicField) {
    // Light in a cell beside a wall, isotropic, in vacuum: in one step of h / c the light that crosses
    // the wall's plane, and so meets the wall, is the cosine-weighted hemisphere, phi / 4 per unit area
    // (Marshak's partial current): a quarter of the cell's light. The open face's flux, the light in the
    // face's sixth of the sphere, is 1/6, and a wall that took only that kept a third of what meets it
    // in the medium beside it (lpv_propagate.comp). The no-gain scale gives 1.5 / 6.5 = 0.23.
    Scene s = walledCube(9.0f, glm::vec3(0.0f), glm::vec3(0.0f));
    LpvSettings settings;
    settings.resolution = 16;
    std::string error;
    auto lpv = LightPropagationVolume::create(s, settings, error);
    ASSERT_NE(lpv, nullptr) << error;
    lpv->seedPoint(glm::vec3(8.5f), glm::vec3(1.0f));
    const double e0 = band0Sum(lpv->readState(), false);
    lpv->propagate(1);
    const double taken = 1.0 - band0Sum(lpv->readState(), false) / e0;
    std::printf("wall beside an isotropic cell: takes %.4f of its light in one step\n", taken);
    EXPECT_NEAR(taken, 0.25, 0.025);
    // Still positive and never gaining: the weight only moves light towards the wall.
    double previous = band0Sum(lpv->readState(), false);
    for (int step = 0; step < 12; ++step) {
        lpv->propagate(1);
        const std::vector<glm::vec4> state = lpv->readState();
        const double e = band0Sum(state, false);
        EXPECT_LE(e, previous * (1.0 + 1e-6)) << "step " << step;
        EXPECT_NEAR(band0Sum(state, true), e, 1e-6 * e0) << "negative band 0";
        previous = e;
    }
}

TEST_F(LpvGpu, ClosedObjectBlocksOnceWhateverTheResolution) {
    // A closed 2 m box (outward normals, one mesh) stops light along +x at its near side only: its
    // blockers for that direction add up to its 4 m^2 silhouette at h = 1 m and at h = 0.5 m, where
    // counting both sides gave 8 m^2 and partial faces in series blocked more on the finer grid. A
    // single-sided sheet still blocks from both sides (WallVoxelisedIntoFacesBlocksTheFlux).
    Scene s = mediumCube(16.0f, glm::vec3(0.01f), glm::vec3(0.1f));
    Mesh box;
    box.name = "box";
    const glm::vec3 lo(6.7f), hi(8.7f);
    const glm::vec3 corners[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                                  {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
    box.positions.assign(std::begin(corners), std::end(corners));
    // Counter-clockwise seen from outside: cross(b - a, c - a) points out.
    box.indices = {0, 3, 2, 0, 2, 1, 4, 5, 6, 4, 6, 7, 0, 4, 7, 0, 7, 3, 1, 2, 6, 1, 6, 5, 0, 1, 5, 0, 5, 4, 3, 7, 6, 3, 6, 2};
    s.meshes.push_back(box);
    for (int resolution : {16, 32}) {
        LpvSettings settings;
        settings.resolution = resolution;
        std::string error;
        auto lpv = LightPropagationVolume::create(s, settings, error);
        ASSERT_NE(lpv, nullptr) << error;
        const float h = lpv->cellSize();
        for (int direction : {0, 1}) {
            glm::dvec3 area(0.0);
            for (const glm::vec4& c : lpv->readOcclusion(direction)) area += glm::dvec3(glm::vec3(c)) * double(h * h);
            for (int k = 0; k < 3; ++k)
                EXPECT_NEAR(area[k], 4.0, 4.0 * 0.03)
                    << "resolution " << resolution << ", direction " << direction << ", axis " << k;
        }
    }
}

TEST_F(LpvGpu, ThinMediumFluenceDoesNotGrowWithResolution) {
    // A 4 m block of sources in the middle of an 8 m cube of thin medium (mean free path 10 m): the
    // converged fluence integrated over the cube is the power times the mean path to the border, a
    // property of the medium and the geometry, not of the grid. The original LPV's clamped-cosine
    // arrival takes 45 % of the net flux out of the light per step, a scattering of 0.6 / h per metre,
    // so its integral grew by ~1.4x per halving of h (a CPU copy of the step: 9.5, 12.9, 18.0 m W at
    // h = 1, 0.5, 0.25 m); the consistent arrival gives 6.7, 7.0, 7.4. Both stay above the straight-path
    // answer (3.6 m W): 2-band light cannot stream like a beam.
    const Scene thin = mediumCube(8.0f, glm::vec3(0.02f), glm::vec3(0.08f));
    std::vector<double> integrals;
    for (int resolution : {8, 16, 32}) {
        LpvSettings settings;
        settings.resolution = resolution;
        std::string error;
        auto lpv = LightPropagationVolume::create(thin, settings, error);
        ASSERT_NE(lpv, nullptr) << error;
        const float h = lpv->cellSize();
        const int a = resolution / 4, b = 3 * resolution / 4, n = (b - a) * (b - a) * (b - a);
        for (int z = a; z < b; ++z)
            for (int y = a; y < b; ++y)
                for (int x = a; x < b; ++x) lpv->seedPoint((glm::vec3(x, y, z) + 0.5f) * h, glm::vec3(1.0f / float(n)));
        lpv->propagate(6 * resolution);
        const std::vector<glm::vec4> accum = lpv->readAccumulated();
        ASSERT_TRUE(allFinite(accum));
        double integral = 0.0;
        for (int z = 0; z < resolution; ++z)
            for (int y = 0; y < resolution; ++y)
                for (int x = 0; x < resolution; ++x) integral += double(lpv->fluence(accum, {x, y, z}, 0)) * h * h * h;
        std::printf("thin medium, %d^3: integrated fluence %.3f m W per W\n", resolution, integral);
        integrals.push_back(integral);
    }
    EXPECT_LT(integrals[2] / integrals[0], 1.2);
    EXPECT_GT(integrals[2] / integrals[0], 0.85);
}

TEST_F(LpvGpu, StiffMediumStaysBoundedWhereTheNaiveStepBlowsUp) {
    // beta h = 8 (h = 1 m): the explicit step multiplies band 0 by 1 - sigma_a h = -1 and band 1 by
    // 1 - beta h = -7; the exponential integrator by exp(-2) and exp(-8).
    const Scene stiff = mediumCube(16.0f, glm::vec3(2.0f), glm::vec3(6.0f));
    std::string error;
    LpvSettings settings;
    settings.resolution = 16;
    auto lpv = LightPropagationVolume::create(stiff, settings, error);
    ASSERT_NE(lpv, nullptr) << error;
    settings.integrator = LpvIntegrator::NaiveExplicit;
    auto naive = LightPropagationVolume::create(stiff, settings, error);
    ASSERT_NE(naive, nullptr) << error;
    for (LightPropagationVolume* v : {lpv.get(), naive.get()}) v->seedPoint(glm::vec3(8.5f), glm::vec3(1.0f));
    const double e0 = band0Sum(lpv->readState(), false);
    lpv->propagate(30);
    naive->propagate(30);
    const std::vector<glm::vec4> good = lpv->readState(), goodAccum = lpv->readAccumulated(), bad = naive->readState();
    EXPECT_TRUE(allFinite(good));
    EXPECT_TRUE(allFinite(goodAccum));
    EXPECT_LE(band0Sum(good, true), e0);
    // Bounded: the accumulated energy is at most the geometric series of the per-step absorption.
    EXPECT_LE(band0Sum(goodAccum, true), e0 / (1.0 - std::exp(-2.0)) * (1.0 + 1e-5));
    const double badSum = band0Sum(bad, true);
    std::printf("stiff beta h = 8, 30 steps: exponential |E| / E0 = %.3g, naive explicit %.3g\n",
                band0Sum(good, true) / e0, badSum / e0);
    EXPECT_TRUE(!std::isfinite(badSum) || badSum > 1e3 * e0) << "the naive step should blow up: " << badSum / e0;
}

TEST_F(LpvGpu, PointSeedApproachesDiffusionFalloff) {
    // A point source of power P in an infinite, dense, nearly conservative medium: the diffusion
    // approximation of the RTE gives the fluence phi(r) = 3 beta P exp(-kappa r) / (4 pi r),
    // kappa = sqrt(3 sigma_a beta) (isotropic phase). beta h = 4 (stiff: without the diffusion-rate
    // streaming of lpv.h the grid would diffuse twice as fast), albedo 0.995: kappa h ~ 0.5, so the
    // falloff is resolved over the cells 2..5 away. Tolerance 20 %: the grid's screened Green's function
    // sits above the continuum's near the source (1.18 at r = 2, 1.05 at 5, same numbers from the
    // lattice random walk the step reduces to) and the vacuum border 3 cells past r = 5 pulls down;
    // streaming everything every step gives 0.77 at r = 2.
    const float h = 1.0f;
    const glm::vec3 sa(0.02f), ss(3.98f);
    const Scene dense = mediumCube(16.0f * h, sa, ss);
    std::string error;
    LpvSettings settings;
    settings.resolution = 16;
    auto lpv = LightPropagationVolume::create(dense, settings, error);
    ASSERT_NE(lpv, nullptr) << error;
    const glm::ivec3 src(8);
    const float power = 1.0f;
    lpv->seedPoint((glm::vec3(src) + 0.5f) * h, glm::vec3(power));
    lpv->propagate(500);  // the slowest mode decays by exp(-0.02) per step: converged to ~5e-5
    const std::vector<glm::vec4> accum = lpv->readAccumulated();
    ASSERT_TRUE(allFinite(accum));
    const double beta = sa.x + ss.x, kappa = std::sqrt(3.0 * sa.x * beta);
    const glm::ivec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int r = 2; r <= 5; ++r) {
        const double analytic = 3.0 * beta * power * std::exp(-kappa * r * h) / (4.0 * std::numbers::pi * r * h);
        for (const glm::ivec3& a : axes) {
            const double phi = lpv->fluence(accum, src + r * a, 0);
            EXPECT_NEAR(phi / analytic, 1.0, 0.2) << "r = " << r << " cells along (" << a.x << "," << a.y << "," << a.z << ")";
        }
        std::printf("diffusion r = %d: LPV %.4g, analytic %.4g (ratio %.3f)\n", r, lpv->fluence(accum, src + r * axes[0], 0),
                    analytic, lpv->fluence(accum, src + r * axes[0], 0) / analytic);
    }
    // Off axis too (the diagonal (2, 2, 1), r = 3), so the grid's anisotropy is within the tolerance.
    const double analytic3 = 3.0 * beta * power * std::exp(-kappa * 3.0 * h) / (4.0 * std::numbers::pi * 3.0 * h);
    EXPECT_NEAR(lpv->fluence(accum, src + glm::ivec3(2, 2, 1), 0) / analytic3, 1.0, 0.2);
}

Image renderLpv(const Scene& scene, const LpvSettings& settings, const std::string& name, double* seconds = nullptr) {
    std::string error;
    VolumetricSettings vs;
    vs.shadowMapSize = 256;
    auto volumes = VolumetricRenderer::create(scene, vs, error);
    EXPECT_NE(volumes, nullptr) << error;
    auto lpv = LightPropagationVolume::create(scene, settings, error);
    EXPECT_NE(lpv, nullptr) << error;
    if (!volumes || !lpv) return Image(kWidth, kHeight);
    gl::RenderTarget target = gl::RenderTarget::create(kWidth, kHeight, true, error);
    EXPECT_TRUE(target && target.isFloat()) << error;
    const float zero[4] = {0, 0, 0, 0};
    glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
    const auto t0 = std::chrono::steady_clock::now();
    volumes->renderSceneDistance(scene.camera, kWidth, kHeight);
    volumes->renderShadowMaps(scene.lightsAt(0.0));
    lpv->update(*volumes);
    lpv->renderMediumScattering(*volumes, scene.camera, target.framebuffer(), kWidth, kHeight);
    EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    Image image = target.readLinear();
    if (seconds) *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    dump(image, name);
    return image;
}

// A spot light far from everything the tests below look at, only so that VolumetricRenderer (the scene
// distance the gather stops at) has a volumetric light; those tests seed the LPV themselves.
void addIdleSpot(Scene& s, const glm::vec3& position) {
    SceneLight sl;
    sl.name = "idle";
    sl.castsVolumetricShadows = true;
    sl.light.type = LightType::Spot;
    sl.light.position = position;
    sl.light.direction = {0.0f, -1.0f, 0.0f};
    sl.light.intensity = glm::vec3(1.0f);
    sl.light.rangeMeters = 1.0f;
    sl.light.cosOuter = std::cos(0.1f);
    sl.light.cosInner = std::cos(0.05f);
    s.lights.push_back(sl);
}

TEST_F(LpvGpu, GatherReadsNoLightBehindAWall) {
    // A wall across a 16 m cube of medium (h = 1 m) at offsets -0.4 .. 0.4 cells from the face its
    // blocker goes to (x = 9), light seeded a cell in front of it. Seen from behind, the medium holds
    // only what the blockers let through; trilinear lookups read the lit cells up to a cell beyond the
    // face, and a wall in the near half of its cell (x = 8.6) put the last 0.4 m of every view ray into
    // the lit cell 8 (lpv_gather.frag). Against the same rays on the lit side, looking at the wall.
    for (float offset : {-0.4f, -0.2f, 0.0f, 0.2f, 0.4f}) {
        const float wallX = 9.0f + offset;
        Scene s = walledCube(wallX, glm::vec3(0.01f), glm::vec3(0.1f));
        addIdleSpot(s, glm::vec3(0.5f));
        std::string error;
        VolumetricSettings vs;
        vs.shadowMapSize = 64;
        auto volumes = VolumetricRenderer::create(s, vs, error);
        ASSERT_NE(volumes, nullptr) << error;
        LpvSettings settings;
        settings.resolution = 16;
        auto lpv = LightPropagationVolume::create(s, settings, error);
        ASSERT_NE(lpv, nullptr) << error;
        ASSERT_NEAR(lpv->cellSize(), 1.0f, 1e-5f);
        lpv->seedPoint(glm::vec3(wallX - 1.3f, 8.5f, 8.5f), glm::vec3(1.0f));
        lpv->propagate(16);
        gl::RenderTarget target = gl::RenderTarget::create(kWidth, kHeight, true, error);
        ASSERT_TRUE(target && target.isFloat()) << error;
        double seen[2] = {};
        for (int side = 0; side < 2; ++side) {
            Camera camera;
            camera.position = glm::vec3(side == 0 ? 14.5f : 2.5f, 8.5f, 8.5f);
            camera.target = glm::vec3(wallX, 8.5f, 8.5f);
            camera.yfovRadians = 1.0f;
            const float zero[4] = {0, 0, 0, 0};
            glClearNamedFramebufferfv(target.framebuffer(), GL_COLOR, 0, zero);
            volumes->renderSceneDistance(camera, kWidth, kHeight);
            lpv->renderMediumScattering(*volumes, camera, target.framebuffer(), kWidth, kHeight);
            const Image image = target.readLinear();
            ASSERT_TRUE(allFinite(image));
            seen[side] = total(image);
        }
        ASSERT_GT(seen[1], 0.0);
        std::printf("wall at x = %.1f: medium seen behind it / in front of it %.4f\n", wallX, seen[0] / seen[1]);
        EXPECT_LT(seen[0], 0.02 * seen[1]) << "wall at x = " << wallX;
    }
}

TEST_F(LpvGpu, ThinHallMatchesPathTracer) {
    // A closed 12 x 6 x 8 m hall of thin medium (the fog hall's: beta 0.1 / m, optical thickness ~1
    // across) lit by a spot under its ceiling, against the path tracer's multiple scattering. Most light
    // meets a wall before it scatters again, so how much of it a wall takes decides the result: with the
    // open face's flux (a wall took 2/3 of an isotropic field's partial current, lpv_propagate.comp)
    // the converged LPV was 1.47x (16^3) and 1.62x (32^3) the reference's total; measured now 1.39x and
    // 1.55x (8x8-block rel. L1 0.48 -> 0.40, 0.62 -> 0.56). The rest is 2-band light in a thin medium,
    // which lingers because it cannot stream like a beam (lpv.h): the bounds say so, they do not hide it.
    Scene s;
    s.name = "thin-hall";
    s.materials.push_back(Material{});
    const glm::vec3 size(12.0f, 6.0f, 8.0f);
    addQuad(s, {0, 0, 0}, {0, 0, size.z}, {size.x, 0, 0});            // floor, facing +y
    addQuad(s, {0, size.y, 0}, {size.x, 0, 0}, {0, 0, size.z});       // ceiling, -y
    addQuad(s, {0, 0, 0}, {size.x, 0, 0}, {0, size.y, 0});            // z = 0, +z
    addQuad(s, {0, 0, size.z}, {0, size.y, 0}, {size.x, 0, 0});       // z = 8, -z
    addQuad(s, {0, 0, 0}, {0, size.y, 0}, {0, 0, size.z});            // x = 0, +x
    addQuad(s, {size.x, 0, 0}, {0, 0, size.z}, {0, size.y, 0});       // x = 12, -x
    SceneLight sl;
    sl.name = "spot";
    sl.castsVolumetricShadows = true;
    sl.light.type = LightType::Spot;
    sl.light.position = {3.0f, 5.5f, 4.0f};
    sl.light.direction = glm::normalize(glm::vec3(0.5f, -1.0f, 0.0f));
    sl.light.intensity = glm::vec3(100.0f);
    sl.light.rangeMeters = 30.0f;
    sl.light.cosOuter = std::cos(0.35f);
    sl.light.cosInner = std::cos(0.3f);
    s.lights.push_back(sl);
    s.medium = Medium{glm::vec3(0.02f), glm::vec3(0.08f), 0.0f};
    s.camera.position = {11.0f, 1.6f, 7.0f};
    s.camera.target = {3.0f, 2.5f, 2.0f};
    s.camera.yfovRadians = 1.1f;
    const EmbreeScene embree(s);
    reference::MediaPathSettings ps;
    ps.width = kWidth;
    ps.height = kHeight;
    ps.samplesPerPixel = 256;
    ps.surfaces = reference::SurfacePaths::None;
    ps.seed = 3;
    Image all = reference::renderMediaPaths(s, embree, s.lightsAt(0.0), s.camera, ps);
    ps.maxScatterEvents = 1;
    const Image single = reference::renderMediaPaths(s, embree, s.lightsAt(0.0), s.camera, ps);
    for (size_t i = 0; i < all.pixels.size(); ++i) all.pixels[i] -= single.pixels[i];
    ASSERT_GT(total(all), 0.0);
    for (int resolution : {16, 32}) {
        LpvSettings settings;
        settings.resolution = resolution;
        settings.iterations = 4 * resolution;  // converged: the light crosses the hall several times
        settings.rsmSeed = false;
        const Image lpv = renderLpv(s, settings, "lpv_thin_hall_ms");
        ASSERT_TRUE(allFinite(lpv));
        const double ratio = total(lpv) / total(all), err = relativeL1(blockMeans(lpv, 8), blockMeans(all, 8));
        std::printf("thin hall, LPV %d^3 x %d steps: total ratio %.3f, rel. L1 (8x8 blocks) %.3f\n", resolution,
                    settings.iterations, ratio, err);
        EXPECT_LT(ratio, 1.6) << resolution;
        EXPECT_GT(ratio, 0.8) << resolution;
    }
}

TEST_F(LpvGpu, MultipleScatteringMatchesPathTracer) {
    const Scene scene = roomScene();
    const EmbreeScene embree(scene);
    // Reference multiple scattering in the medium: all scattering orders minus the first, the same
    // sample keys for both so every path's single-scattering prefix cancels; medium only, against the
    // LPV without its RSM seed (the surface bounce is lpv_rsm_gpu_test's).
    reference::MediaPathSettings ps;
    ps.width = kWidth;
    ps.height = kHeight;
    ps.samplesPerPixel = 1024;
    ps.surfaces = reference::SurfacePaths::None;
    ps.seed = 7;
    const auto t0 = std::chrono::steady_clock::now();
    Image all = reference::renderMediaPaths(scene, embree, scene.lightsAt(0.0), scene.camera, ps);
    ps.maxScatterEvents = 1;
    const Image single = reference::renderMediaPaths(scene, embree, scene.lightsAt(0.0), scene.camera, ps);
    for (size_t i = 0; i < all.pixels.size(); ++i) all.pixels[i] -= single.pixels[i];
    const double refSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    dump(all, "lpv_room_reference_ms");
    dump(single, "lpv_room_reference_single");
    ASSERT_GT(total(all), 0.0);
    // The reference's own noise: another seed's estimate at a quarter of the samples against it.
    ps.seed = 8;
    ps.samplesPerPixel /= 4;
    ps.maxScatterEvents = MediaPathSettingsDefaultEvents;
    Image other = reference::renderMediaPaths(scene, embree, scene.lightsAt(0.0), scene.camera, ps);
    ps.maxScatterEvents = 1;
    const Image otherSingle = reference::renderMediaPaths(scene, embree, scene.lightsAt(0.0), scene.camera, ps);
    for (size_t i = 0; i < other.pixels.size(); ++i) other.pixels[i] -= otherSingle.pixels[i];
    const double noise = relativeL1(blockMeans(other, 8), blockMeans(all, 8));

    // 16 steps at 16^3: light crosses the grid once. Fewer steps cut multiple scattering short (8: total
    // 0.61 of the reference); more settle at 1.16 (32 and 64 steps; 1.25 while walls took only the open
    // face's flux, lpv_propagate.comp), 2-band light's bias in this optically thin room (lpv.h). The
    // original LPV's clamped-cosine arrival, whose step scattered light that the medium does not, kept
    // it lingering up to 1.7 at 64 steps; the sweep below prints both.
    LpvSettings settings;
    settings.resolution = 16;
    settings.iterations = 16;
    settings.rsmSeed = false;  // the reference has no surface bounces here (lpv_rsm_gpu_test has them)
    double lpvSeconds = 0.0;
    const Image lpv = renderLpv(scene, settings, "lpv_room_ms", &lpvSeconds);
    ASSERT_TRUE(allFinite(lpv));
    const double err = relativeL1(blockMeans(lpv, 8), blockMeans(all, 8)), ratio = total(lpv) / total(all);
    double convergedRatio = 0.0;
    for (int iterations : {8, 32, 64}) {
        settings.iterations = iterations;
        const Image sweep = renderLpv(scene, settings, "lpv_room_sweep");
        convergedRatio = total(sweep) / total(all);
        std::printf("  %2d steps: rel. L1 (8x8 blocks) %.3f, total ratio %.3f\n", iterations,
                    relativeL1(blockMeans(sweep, 8), blockMeans(all, 8)), convergedRatio);
    }
    settings.iterations = 0;
    const Image seedOnly = renderLpv(scene, settings, "lpv_room_seed_only");
    const double errSeed = relativeL1(blockMeans(seedOnly, 8), blockMeans(all, 8));
    std::printf("room 96x72, LPV 16^3 x 16 steps: rel. L1 (8x8 blocks) %.3f, total ratio %.3f, seed only %.3f; "
                "multiple / single scattering %.3f; a 256-spp estimate differs by %.3f (reference %.1f s, LPV %.2f s)\n",
                err, ratio, errSeed, total(all) / total(single), noise, refSeconds, lpvSeconds);
    // Measured 0.145 and 1.03 at 1024 spp (0.17 and 1.07 before the walls took the light that meets
    // them and the gather stopped reading across them), where two 1024-spp reference estimates differ
    // by 0.17 (8x8 blocks): next-event estimation towards the point light has a heavy tail here.
    EXPECT_LT(err, 0.25);
    EXPECT_NEAR(ratio, 1.0, 0.25);
    EXPECT_LT(convergedRatio, 1.4);  // 64 steps: converged (1.16), no longer lingering (1.7 before)
    EXPECT_GT(errSeed, err + 0.1);  // the propagation is what gets it right
}

}  // namespace
}  // namespace lw::media
