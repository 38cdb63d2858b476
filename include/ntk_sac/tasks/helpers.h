// Helpers shared by every domain: random draws, quaternions, dm_control's joint randomiser.
#pragma once

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace ntk_sac::tasks {

/// Elements of a row-major 3x3 rotation matrix (mjData::xmat): kXZ is row x, column z, i.e. the
/// world-x component of the body's z axis, as dm_control names them (xmat[body, 'xz']).
enum MatElement { kXX = 0, kXY, kXZ, kYX, kYY, kYZ, kZX, kZY, kZZ };

/// Uniform in [lo, hi). Built on generate_canonical so that a seed gives the same numbers
/// regardless of distribution-object state.
double uniform(std::mt19937_64& rng, double lo, double hi);
/// Standard normal (Box-Muller, no cached second value).
double standard_normal(std::mt19937_64& rng);

/// Random unit quaternions (w, x, y, z).
/// normalize(randn(4)): uniform on SO(3) (dm_control's random_quaternion).
void random_quaternion_gaussian(std::mt19937_64& rng, mjtNum quat[4]);
/// normalize(rand(4)) with rand uniform on [0, 1)^4: what dm_control's randomiser does for free
/// joints (not uniform on SO(3), kept for equivalence).
void random_quaternion_positive(std::mt19937_64& rng, mjtNum quat[4]);
/// A rotation about a random axis by an angle uniform in [0, max_angle] (limited ball joints).
void random_limited_quaternion(std::mt19937_64& rng, double max_angle, mjtNum quat[4]);

/// dm_control's randomize_limited_and_rotational_joints, joint by joint in model order:
/// limited hinge/slide ~ U(range); unlimited hinge ~ U(-pi, pi); unlimited slide unchanged;
/// ball joint: limited ~ random_limited_quaternion(range[1]), else random_quaternion_gaussian;
/// free joint: orientation random_quaternion_positive, position unchanged.
void randomize_limited_and_rotational_joints(const mjModel* model, mjData* data,
                                             std::mt19937_64& rng);

/// True if v is NaN, infinite or larger in magnitude than MuJoCo's mjMAXVAL (its "bad" test).
inline bool is_bad_value(mjtNum v) { return !(std::fabs(v) <= mjMAXVAL); }

}  // namespace ntk_sac::tasks
