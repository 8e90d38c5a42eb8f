#include <gtest/gtest.h>

#include "core/malloc_config.h"

int main(int argc, char** argv) {
  afb::ConfigureProcess();
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
