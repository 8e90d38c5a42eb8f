// The --tt-* flags `train`, `run` and `sweep` share: AF-Guide[TT]'s beam search.
#include <fmt/format.h>

#include "suite/cli/commands.h"
#include "suite/presets.h"
#include "suite/runner.h"

namespace afb::cli {

void AddTtFlags(CLI::App* cmd, runner::TtFlags* flags, const std::string& defaults) {
  for (size_t i = 0; i < kTtSearchFields.size(); ++i) {
    const TtSearchField& f = kTtSearchFields[i];
    cmd->add_option_function<int>(
           f.flag, [flags, i](const int& v) { flags->values[i] = v; },
           fmt::format("{} (default: {})", f.help, defaults))
        ->type_name("INT")
        ->group("AF-Guide[TT] beam search");
  }
}

}  // namespace afb::cli
