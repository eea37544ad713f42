// Heap allocations of the hot paths, counted by replacing malloc: in a test
// binary of its own (ortholab_alloc_tests), so every other test runs with
// the C library's malloc untouched.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <iostream>

#include "model/linearize.h"
#include "mpc_shaped_qp.h"
#include "qp/riccati_ipm.h"
#include "riccati_test_util.h"
#include "xmate_start.h"

// Counts the heap allocations of this test binary (operator new and
// Eigen both end in malloc): the binary holds only this file, so no other
// test runs under the replaced malloc. glibc lets the executable interpose
// malloc.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
// Not under a sanitizer: its runtime owns malloc and calls it before this
// binary's statics exist.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ORTHOLAB_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define ORTHOLAB_SANITIZED 1
#endif
#endif
#if defined(__GLIBC__) && !defined(ORTHOLAB_SANITIZED)
#define ORTHOLAB_COUNTS_MALLOC 1
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace ortholab {
namespace {

// A warm solve of a QP with the structure of the previous one allocates
// only the returned solution: no more than copying that solution does;
// into an existing solution, nothing.
TEST(RiccatiIpmTest, WarmSolveAllocatesOnlyTheSolution) {
#ifndef ORTHOLAB_COUNTS_MALLOC
  GTEST_SKIP() << "malloc is counted on glibc only, without a sanitizer";
#endif
  for (int m : {2, 7}) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 101u);
    RiccatiIpmSolver solver;
    ASSERT_EQ(solver.Solve(qp).status, QpStatus::kSolved);
    ASSERT_EQ(solver.Solve(qp).status, QpStatus::kSolved);
    const long before = g_allocations.load();
    const OcpQpSolution sol = solver.Solve(qp);
    const long solve_allocations = g_allocations.load() - before;
    ASSERT_EQ(sol.status, QpStatus::kSolved);
    EXPECT_TRUE(solver.last_structure().warm_started);
    const long before_copy = g_allocations.load();
    const OcpQpSolution copy = sol;
    const long copy_allocations = g_allocations.load() - before_copy;
    std::cout << "m=" << m << ": solve " << solve_allocations
              << " allocations, copy of the solution " << copy_allocations
              << "\n";
    EXPECT_LE(solve_allocations, copy_allocations) << "m=" << m;
    EXPECT_EQ(copy.iterations, sol.iterations);
    // Into a solution of the same shape (as the MPC solves): nothing, and
    // the same answer as Solve from the same history (a twin solver).
    RiccatiIpmSolver twin;
    for (int i = 0; i < 3; ++i) twin.Solve(qp);
    OcpQpSolution into = sol;
    const long before_into = g_allocations.load();
    solver.SolveInto(qp, &into);
    const long into_allocations = g_allocations.load() - before_into;
    ASSERT_EQ(into.status, QpStatus::kSolved);
    EXPECT_EQ(into_allocations, 0) << "m=" << m;
    const OcpQpSolution ref = twin.Solve(qp);
    EXPECT_EQ(into.objective, ref.objective) << "m=" << m;
    EXPECT_EQ(MaxDiff(into.u, ref.u), 0.0) << "m=" << m;
  }
}

// The MPC relinearises every step: after its first call, Linearize
// allocates nothing with either scheme (the forward one's mass matrix,
// Hessian and Cholesky factors are sized in the constructor).
TEST(StirlingLinearizerTest, LinearizeAllocatesNothing) {
#ifndef ORTHOLAB_COUNTS_MALLOC
  GTEST_SKIP() << "malloc is counted on glibc only, without a sanitizer";
#endif
  const testing::XmateAtStart arm = testing::LoadXmateAtStart();
  const mjModel* m = arm.model.get();
  const DataPtr& data = arm.data;
  const std::vector<int>& joints = arm.joints;
  const std::vector<int>& actuators = arm.actuators;
  const int site = mj_name2id(m, mjOBJ_SITE, "ee");
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(7, 0.5);
  for (DifferenceScheme scheme :
       {DifferenceScheme::kCentral, DifferenceScheme::kForward}) {
    StirlingConfig config;
    config.scheme = scheme;
    StirlingLinearizer lin(m, joints, actuators, site, {0, 1}, config);
    lin.Linearize(data.get(), tau);
    const long before = g_allocations.load();
    for (int i = 0; i < 20; ++i) lin.Linearize(data.get(), tau);
    EXPECT_EQ(g_allocations.load() - before, 0) << DifferenceSchemeName(scheme);
  }
}

}  // namespace
}  // namespace ortholab
