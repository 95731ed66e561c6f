// The CPU side of the light volume's grid (shared/light_volume.*): the concentric map's inverse, and
// the rows of cells the eye's count draws for the fixed grid (VolumetricSettings::countInFrontOfSurface).
#include <gtest/gtest.h>

#include <cmath>

#include "shared/light_volume.h"

namespace lw {
namespace {

TEST(LightVolumeGrid, ConcentricSquareInvertsConcentricDisk) {
    for (int j = 0; j <= 40; ++j) {
        for (int i = 0; i <= 40; ++i) {
            const glm::dvec2 s(i / 20.0 - 1.0, j / 20.0 - 1.0);
            const glm::dvec2 back = concentricSquare(concentricDisk(s));
            EXPECT_NEAR(back.x, s.x, 1e-12) << s.x << ", " << s.y;
            EXPECT_NEAR(back.y, s.y, 1e-12) << s.x << ", " << s.y;
        }
    }
}

TEST(LightVolumeGrid, RowsAroundHoldEveryGridDirection) {
    Light spot;
    spot.type = LightType::Spot;
    spot.position = {1.0f, 2.0f, 3.0f};
    spot.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
    spot.cosOuter = std::cos(0.6f);
    const SpotShadowFrame frame = spotShadowFrame(spot);
    constexpr int n = 65;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; i += 7) {
            // light_volume_grid.glsl's direction of grid vertex (i, j), which lies on cell rows j - 1 and j
            const glm::dvec2 disk = concentricDisk(glm::dvec2(i, j) / double(n - 1) * 2.0 - 1.0);
            const glm::vec3 dir = glm::normalize(frame.axis + frame.tanOuter * (float(disk.x) * frame.u + float(disk.y) * frame.v));
            const GridRows rows = lightVolumeRowsAround(frame, dir, n);
            EXPECT_LE(rows.first, std::max(j - 1, 0)) << i << ", " << j;
            EXPECT_GE(rows.last, std::min(j, n - 2)) << i << ", " << j;
            EXPECT_LE(rows.last - rows.first, 2);
        }
    }
    // Outside the cone, and behind the light: nothing to cross.
    const glm::vec3 wide = glm::normalize(frame.axis + 2.0f * frame.tanOuter * frame.u);
    EXPECT_GT(lightVolumeRowsAround(frame, wide, n).first, lightVolumeRowsAround(frame, wide, n).last);
    EXPECT_GT(lightVolumeRowsAround(frame, -frame.axis, n).first, lightVolumeRowsAround(frame, -frame.axis, n).last);
}

}  // namespace
}  // namespace lw
