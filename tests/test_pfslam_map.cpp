// The host map's update (kernels/pfslam/map.h): Bresenham's cells, the log odds a beam leaves,
// the same map whatever order the beams come in, and the incrementally updated score map equal
// to one computed by brute force over the whole grid (nearest occupied cell by exhaustive search)
// after every cycle of random scans, for both score models.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "pfslam/map.h"
#include "testing/fixtures.h"

namespace slamperf::pfslam {
namespace {

using testkit::uniform;

std::vector<std::pair<int, int>> lineCells(int x0, int y0, int x1, int y1) {
  std::vector<std::pair<int, int>> cells;
  bresenham(x0, y0, x1, y1, [&](int x, int y) { cells.emplace_back(x, y); });
  return cells;
}

TEST(PfSlamBresenham, StepsOneCellAlongTheMajorAxis) {
  EXPECT_EQ(lineCells(2, 3, 2, 3), (std::vector<std::pair<int, int>>{{2, 3}}));
  EXPECT_EQ(lineCells(0, 0, 3, 0), (std::vector<std::pair<int, int>>{{0, 0}, {1, 0}, {2, 0}, {3, 0}}));
  EXPECT_EQ(lineCells(0, 0, -2, -2), (std::vector<std::pair<int, int>>{{0, 0}, {-1, -1}, {-2, -2}}));
  // Halfway cells (x = 1 and 3 lie midway between two rows) go to the next row.
  EXPECT_EQ(lineCells(0, 0, 4, 2), (std::vector<std::pair<int, int>>{{0, 0}, {1, 1}, {2, 1}, {3, 2}, {4, 2}}));
  for (const auto& [x1, y1] : std::vector<std::pair<int, int>>{{7, -3}, {-5, 11}, {1, -9}, {-8, -8}}) {
    const auto cells = lineCells(1, 2, x1, y1);
    ASSERT_EQ(cells.size(), size_t(std::max(std::abs(x1 - 1), std::abs(y1 - 2)) + 1));
    EXPECT_EQ(cells.back(), std::make_pair(x1, y1));
    for (size_t i = 1; i < cells.size(); ++i) {
      EXPECT_LE(std::abs(cells[i].first - cells[i - 1].first), 1);
      EXPECT_LE(std::abs(cells[i].second - cells[i - 1].second), 1);
    }
  }
}

PfMapModel model(PfScoreModel score) {
  PfMapModel m{};
  m.logOddsOccupied = 0.85f, m.logOddsFree = -0.4f, m.logOddsMin = -2, m.logOddsMax = 3.5f;
  m.occupiedThreshold = 0.5f, m.freeRange = 2;
  m.score = score, m.gain = 1.5f;
  m.sigma = 0.12f, m.zHit = 0.8f, m.zRand = 0.2f, m.maxDistance = 0.45f;
  return m;
}

// A grid of 0.1 m cells, 47 x 39 (odd, so no pass can assume even sizes), its corner at (-2, -1.5).
HostMap smallMap(const PfMapModel& m) { return makeHostMap({-2.0f, -1.5f, 0.1f, 47, 39, 0}, m); }

TEST(PfSlamMap, ABeamFreesItsCellsAndOccupiesItsEnd) {
  const PfMapModel m = model(PfScoreModel::count);
  HostMap map = smallMap(m);
  // From the centre of cell (20, 15) straight along +x to the centre of cell (30, 15).
  const PfPose laser{-2.0f + 2.05f, -1.5f + 1.55f, 0};
  PfScan scan;
  scan.hits.push_back({1.0f, 0.0f});
  const CellBox box = updateMap(map, laser, scan, m);
  for (int x = 0; x < 47; ++x)
    for (int y = 0; y < 39; ++y) {
      const float l = map.logOdds[size_t(x + 47 * y)];
      const float expected = y != 15 || x < 20 || x > 30 ? 0.0f : x == 30 ? 0.85f : -0.4f;
      ASSERT_EQ(l, expected) << x << ", " << y;
    }
  EXPECT_EQ(map.score[30 + 47 * 15], 1.5f);
  // One cell flipped; the count model's reach is 0.
  EXPECT_EQ(box.x0, 30);
  EXPECT_EQ(box.x1, 31);
  EXPECT_EQ(box.y0, 15);
  EXPECT_EQ(box.y1, 16);
}

PfScan randomScan(testkit::Rng& rng, int hits, int misses) {
  PfScan scan;
  for (int i = 0; i < hits + misses; ++i) {
    const double a = uniform(rng, -3.2, 3.2), r = uniform(rng, 0.05, 3.5);  // some end off the grid
    (i < hits ? scan.hits : scan.misses).push_back({float(r * std::cos(a)), float(r * std::sin(a))});
  }
  return scan;
}

PfPose randomPose(testkit::Rng& rng) {
  return {float(uniform(rng, -1.5, 2.2)), float(uniform(rng, -1.2, 2.2)), float(uniform(rng, -3.1, 3.1))};
}

using PfSlamMapRandom = testkit::SeededTest;

TEST_F(PfSlamMapRandom, DoesNotDependOnTheBeamsOrder) {
  for (PfScoreModel score : {PfScoreModel::count, PfScoreModel::likelihood}) {
    const PfMapModel m = model(score);
    HostMap a = smallMap(m), b = smallMap(m);
    for (int cycle = 0; cycle < 5; ++cycle) {
      const PfPose laser = randomPose(rng_);
      PfScan scan = randomScan(rng_, 60, 20);
      updateMap(a, laser, scan, m);
      std::shuffle(scan.hits.begin(), scan.hits.end(), rng_);
      std::shuffle(scan.misses.begin(), scan.misses.end(), rng_);
      updateMap(b, laser, scan, m);
      ASSERT_EQ(std::memcmp(a.logOdds.data(), b.logOdds.data(), sizeof(float) * a.logOdds.size()), 0);
      ASSERT_EQ(std::memcmp(a.score.data(), b.score.data(), sizeof(float) * a.score.size()), 0);
    }
  }
}

// The score of every cell from scratch: the nearest occupied cell by exhaustive search.
std::vector<float> bruteForceScore(const HostMap& map, const PfMapModel& m) {
  const int w = map.grid.width, h = map.grid.height;
  std::vector<float> score(map.score.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(x + w * y);
      if (m.score == PfScoreModel::count) {
        score[i] = map.logOdds[i] > m.occupiedThreshold ? m.gain : 0.0f;
        continue;
      }
      long best = -1;
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u)
          if (map.logOdds[size_t(u + w * v)] > m.occupiedThreshold) {
            const long d2 = long(u - x) * (u - x) + long(v - y) * (v - y);
            if (best < 0 || d2 < best) best = d2;
          }
      const double d = best < 0 ? m.maxDistance
                                : std::min(std::sqrt(double(best)) * double(map.grid.resolution), double(m.maxDistance));
      score[i] = float(double(m.gain) * std::log(double(m.zHit) * std::exp(-d * d / (2.0 * double(m.sigma) * double(m.sigma))) +
                                                 double(m.zRand)));
    }
  return score;
}

TEST_F(PfSlamMapRandom, ScoreMapEqualsBruteForceAfterEveryCycle) {
  for (PfScoreModel score : {PfScoreModel::likelihood, PfScoreModel::count}) {
    SCOPED_TRACE(score == PfScoreModel::count ? "count" : "likelihood");
    const PfMapModel m = model(score);
    HostMap map = smallMap(m);
    EXPECT_EQ(map.grid.outside, emptyScore(m));
    ASSERT_EQ(bruteForceScore(map, m), map.score);
    for (int cycle = 0; cycle < 12; ++cycle) {
      const std::vector<float> before = map.score;
      const CellBox box = updateMap(map, randomPose(rng_), randomScan(rng_, 40, 10), m);
      const std::vector<float> expected = bruteForceScore(map, m);
      for (size_t i = 0; i < expected.size(); ++i) {
        const int x = int(i % 47), y = int(i / 47);
        ASSERT_EQ(map.score[i], expected[i]) << "cycle " << cycle << " cell " << x << ", " << y;
        const bool inBox = x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1;
        if (!inBox) {
          ASSERT_EQ(map.score[i], before[i]) << "changed outside the returned box";
        }
      }
    }
  }
}

}  // namespace
}  // namespace slamperf::pfslam
