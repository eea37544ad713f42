// The run-time choice of the QP kernels' instruction-set path
// (src/qp/kernel_isa.h): ORTHOLAB_ISA's values, and its refusals.
#include "qp/kernel_isa.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

namespace ortholab {
namespace {

TEST(KernelIsaTest, ValuesChooseThePath) {
  const KernelIsa best =
      CpuHasAvx2Fma() ? KernelIsa::kAvx2Fma : KernelIsa::kPortable;
  EXPECT_EQ(KernelIsaFor(""), best);
  EXPECT_EQ(KernelIsaFor("auto"), best);
  EXPECT_EQ(KernelIsaFor("portable"), KernelIsa::kPortable);
  if (CpuHasAvx2Fma()) {
    EXPECT_EQ(KernelIsaFor("avx2"), KernelIsa::kAvx2Fma);
  } else {
    EXPECT_THROW(KernelIsaFor("avx2"), InputError);
  }
  EXPECT_STREQ(KernelIsaName(KernelIsa::kPortable), "portable");
  EXPECT_STREQ(KernelIsaName(KernelIsa::kAvx2Fma), "avx2+fma");
}

TEST(KernelIsaTest, AnUnknownValueNamesTheVariable) {
  try {
    KernelIsaFor("sse9");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("ORTHOLAB_ISA"), std::string::npos) << what;
    EXPECT_NE(what.find("sse9"), std::string::npos) << what;
  }
  EXPECT_THROW(KernelIsaFor("Portable"), InputError);
}

}  // namespace
}  // namespace ortholab
