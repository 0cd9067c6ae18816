#include <gtest/gtest.h>

#include <random>

#include "common/factor_testing.h"
#include "vipsodom/graph/key.h"
#include "vipsodom/graph/so3.h"
#include "vipsodom/graph/values.h"

namespace vipsodom {
namespace {

TEST(Symbol, PrintsAndRoundTrips) {
  EXPECT_EQ(Symbol(X(3)).string(), "x3");
  EXPECT_EQ(keyToString(S(12)), "s12");
  EXPECT_EQ(keysToString({X(1), V(1), L(200)}), "{x1, v1, l200}");
  std::mt19937_64 rng(1);
  for (char c : std::string("xvlsabz")) {
    const std::uint64_t index = rng() & Symbol::kMaxIndex;
    const Symbol symbol(Symbol(c, index).key());
    EXPECT_EQ(symbol.chr(), c);
    EXPECT_EQ(symbol.index(), index);
    EXPECT_EQ(Symbol::parse(Symbol(c, index).string()).key(), Symbol(c, index).key());
  }
  EXPECT_NE(X(1), V(1));
  EXPECT_THROW(Symbol('x', Symbol::kMaxIndex + 1), std::invalid_argument);
  EXPECT_THROW(Symbol::parse("3x"), std::invalid_argument);
  EXPECT_THROW(Symbol::parse("x"), std::invalid_argument);
  EXPECT_THROW(Symbol::parse("x1a"), std::invalid_argument);
}

TEST(Values, TypedAccessAndErrorsNameTheKey) {
  Values values;
  const Pose3 pose = Pose3::fromYaw(0.3, {1, 2, 3});
  values.insert(X(0), pose);
  values.insert(V(0), SpeedBias{});
  values.insert(L(5), InverseDepth{0.25});
  values.insert(S(1), Point3(1, 2, 0));
  values.insert(Symbol('p', 1), Point2(4, 5));
  EXPECT_EQ(values.size(), 5u);
  EXPECT_TRUE(values.at<Pose3>(X(0)).translation.isApprox(pose.translation));
  EXPECT_NEAR(values.at<Pose3>(X(0)).rotation.angularDistance(pose.rotation), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(values.at<InverseDepth>(L(5)).value, 0.25);
  EXPECT_EQ(values.at<Point2>(Symbol('p', 1)), Point2(4, 5));

  try {
    values.at<Pose3>(X(9));
    FAIL() << "missing key must throw";
  } catch (const ValuesError& e) {
    EXPECT_NE(std::string(e.what()).find("x9"), std::string::npos) << e.what();
  }
  try {
    values.at<Pose3>(V(0));
    FAIL() << "wrong type must throw";
  } catch (const ValuesError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("v0"), std::string::npos) << message;
    EXPECT_NE(message.find("SpeedBias"), std::string::npos) << message;
  }
  EXPECT_THROW(values.insert(X(0), pose), ValuesError);
  EXPECT_THROW(values.erase(X(7)), ValuesError);
}

TEST(Values, BlocksStayInPlaceAndCopiesAreDeep) {
  Values values;
  for (int i = 0; i < 10; ++i) values.insert(X(i), Pose3::fromYaw(i, {double(i), 0, 0}));
  const double* block = values.data(X(5));
  for (int i = 10; i < 1000; ++i) values.insert(X(i), Pose3());
  values.erase(X(4));
  values.update(X(5), Pose3::fromYaw(0.0, {42, 0, 0}));
  EXPECT_EQ(values.data(X(5)), block);
  EXPECT_DOUBLE_EQ(block[0], 42.0);

  Values copy = values;
  EXPECT_NE(copy.data(X(5)), block);
  copy.update(X(5), Pose3());
  EXPECT_DOUBLE_EQ(values.at<Pose3>(X(5)).translation.x(), 42.0);
}

// retract(x, local(x, y)) == y and local(x, retract(x, d)) == d for every built-in type.
TEST(VariableTypes, RetractAndLocalCoordinatesAreInverse) {
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (const std::string name : {"Pose3", "SpeedBias", "InverseDepth", "Point3", "Point2"}) {
    const VariableType& type = VariableTypeRegistry::global().get(name);
    for (int trial = 0; trial < 50; ++trial) {
      Eigen::VectorXd x(type.ambient_size), y(type.ambient_size), d(type.tangent_size);
      for (int i = 0; i < type.ambient_size; ++i) {
        x[i] = gauss(rng);
        y[i] = gauss(rng);
      }
      for (int i = 0; i < type.tangent_size; ++i) d[i] = 0.3 * gauss(rng);
      if (name == "Pose3") {
        x.tail<4>().normalize();
        y.tail<4>().normalize();
        if (x.tail<4>().dot(y.tail<4>()) < 0) y.tail<4>() *= -1.0;  // same hemisphere
      }
      Values values;
      values.insert(X(0), name, x.data());
      Values target;
      target.insert(X(0), name, y.data());
      const Eigen::VectorXd local = values.localCoordinates(X(0), target);
      Values moved = values;
      moved.retract(X(0), local);
      const Eigen::Map<const Eigen::VectorXd> y_back(moved.data(X(0)), type.ambient_size);
      EXPECT_LT((y_back - y).norm(), 1e-9) << name;

      Values stepped = values;
      stepped.retract(X(0), d);
      EXPECT_LT((values.localCoordinates(X(0), stepped) - d).norm(), 1e-9) << name;
    }
  }
}

// The exact d(y ⊟ x0)/dy of Pose3 against central differences along the manifold at y.
TEST(VariableTypes, PoseMinusJacobianIsExact) {
  std::mt19937 rng(5);
  const VariableType& type = VariableTypeRegistry::global().get("Pose3");
  for (int trial = 0; trial < 20; ++trial) {
    double x0[7], y[7];
    VariableTraits<Pose3>::toBlock(testing::randomPose(rng), x0);
    Pose3 near = VariableTraits<Pose3>::fromBlock(x0);
    near = near * Pose3(so3::exp(Eigen::Vector3d::Random() * 0.8), Eigen::Vector3d::Random());
    VariableTraits<Pose3>::toBlock(near, y);
    const Eigen::MatrixXd analytic = type.minusJacobianAt(y, x0) * type.plusJacobian(y);
    Eigen::MatrixXd numeric(6, 6);
    for (int k = 0; k < 6; ++k) {
      Eigen::VectorXd d = Eigen::VectorXd::Zero(6);
      d[k] = 1e-6;
      const Eigen::VectorXd yp = type.plus(y, d), ym = type.plus(y, -d);
      numeric.col(k) = (type.minus(yp.data(), x0) - type.minus(ym.data(), x0)) / 2e-6;
    }
    EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff(), 1e-6) << analytic << "\n\n" << numeric;
  }
}

TEST(VariableTypes, UnknownTypeListsRegisteredOnes) {
  try {
    VariableTypeRegistry::global().get("Pose2");
    FAIL();
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("Pose3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vipsodom
