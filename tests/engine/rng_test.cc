#include "phri/rng.h"

#include <gtest/gtest.h>

#include <cmath>

namespace phri {
namespace {

TEST(Rng, SameSeedSameSequence) {
  Rng a(42), b(42);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.next(), b.next());
}

TEST(Rng, RestoreReplaysExactly) {
  Rng a(7);
  for (int i = 0; i < 11; ++i) a.normal();
  const Rng::State st = a.state();
  const double x = a.normal(), y = a.uniform();
  Rng b(0);
  b.restore(st);
  EXPECT_EQ(b.normal(), x);
  EXPECT_EQ(b.uniform(), y);
}

TEST(Rng, UniformAndNormalMoments) {
  Rng r(1);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = r.normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
}

TEST(Rng, BelowIsInRangeAndCoversIt) {
  Rng r(3);
  int counts[5] = {0, 0, 0, 0, 0};
  for (int i = 0; i < 5000; ++i) ++counts[r.below(5)];
  for (int c : counts) EXPECT_GT(c, 800);
}

TEST(Rng, SplitStreamsDiffer) {
  Rng r(9);
  EXPECT_NE(r.split(0).next(), r.split(1).next());
  EXPECT_EQ(r.split(4).next(), Rng(9).split(4).next());
}

}  // namespace
}  // namespace phri
