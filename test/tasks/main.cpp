// gtest entry point of test_tasks (catkin_add_gtest links gtest without its main).
#include <gtest/gtest.h>

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
