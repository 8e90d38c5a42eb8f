#include <gtest/gtest.h>

#include "suite/core/malloc_config.h"

int main(int argc, char** argv) {
  afb::ConfigureMalloc();
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
