// ComputeDistinction's pieces (api/distinction_build.h) on a small built store.
#include "api/distinction_build.h"

#include <gtest/gtest.h>

#include "tests/api/built_store.h"

namespace shapedb {
namespace {

// A regression test: under a class override (a cross-validation fold), the likelihood Gaussian
// of each scale is fitted on exactly the descriptors of the meshes in the lists. A held-out
// mesh once stopped the walk over the meshes, so that every row pooled after the first held-out
// mesh was never filled and the fit read uninitialized memory (a fold then failed with "not
// positive definite", or fitted a Gaussian of mostly zero rows).
TEST(DistinctionBuildTest, AFoldsLikelihoodGaussianIsFittedOnItsTrainingMeshesAlone) {
  testing::TempDir dir;
  const testing::BuiltStore b = testing::MakeBuiltStore(dir.File("db"), false);
  const auto snap = b.store->GetSnapshot();
  storage::DistinctionState state = b.store->ReadDistinctionState(snap.get()).value().value();
  state.lists_unclassified = false;  // held out: not in the lists
  ClassOverride training;
  std::vector<MeshId> trained;
  ASSERT_OK(b.store->ForEachMesh(snap.get(), [&](const MeshInfo& m) {
    // The first two meshes are held out, and one in the middle.
    if (m.id > 2 && m.id != 7 && !m.class_name.empty()) training.emplace(m.id, m.class_name), trained.push_back(m.id);
    return Status::OK();
  }));
  ASSERT_GE(trained.size(), 8u);
  const Result<ComputedDistinction> c =
      ComputeBuildDistinction(*b.store, snap.get(), b.config, state, /*predict_classes=*/false, &training);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  const DescriptorType type = static_cast<DescriptorType>(state.descriptor_type);
  for (std::size_t k = 0; k < b.config.options.scales.size(); ++k) {
    Eigen::VectorXd sum;
    std::size_t rows = 0;
    for (MeshId id : trained) {
      const storage::DescriptorBlock d =
          b.store->ReadDescriptor(snap.get(), storage::PcaKind(type), static_cast<std::uint8_t>(k), id).value();
      if (sum.size() == 0) sum = Eigen::VectorXd::Zero(d.values.cols());
      sum += d.values.cast<double>().colwise().sum().transpose();
      rows += static_cast<std::size_t>(d.values.rows());
    }
    const Eigen::VectorXd mean = sum / static_cast<double>(rows);
    const Eigen::VectorXd& fitted = c->models[k].gaussian.mean;
    ASSERT_EQ(fitted.size(), mean.size());
    EXPECT_LT((fitted - mean).norm(), 1e-6 * (1 + mean.norm())) << "scale index " << k;
  }
}

}  // namespace
}  // namespace shapedb
