// SPDX-License-Identifier: MIT
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "kernel_table.h"

namespace animera::cli {
namespace {

constexpr const char* kHelp =
    "usage: animera bench kernel [--joints N] [--isa NAME] [--quick]\n"
    "\n"
    "Times the retarget kernel against a naive world-space implementation, a GLM quaternion loop and\n"
    "memcpy, side by side in one run, and the FMA bound of the ISA. Prints a table, then one JSON line.\n"
    "\n"
    "  --joints N    joints per skeleton (default 150)\n"
    "  --isa NAME    scalar|avx2|avx512 (default: the best this CPU runs)\n"
    "  --quick       a short run, for smoke tests\n";

}  // namespace

int RunBench(const std::vector<std::string>& arguments) {
  if (arguments.empty() || arguments[0] == "--help") {
    std::printf("%s", kHelp);
    return arguments.empty() ? kExitUsage : kExitOk;
  }
  if (arguments[0] != "kernel") return Fail("unknown benchmark '" + arguments[0] + "' (see animera bench --help)", kExitUsage);
  Result<Args> args = ParseArgs({arguments.begin() + 1, arguments.end()}, {{"joints"}, {"isa"}, {"quick", false}, {"help", false}});
  if (!args) return Fail(args.message(), kExitUsage);
  if (args->Has("help")) {
    std::printf("%s", kHelp);
    return kExitOk;
  }
  bench::KernelComparisonOptions options;
  options.isa = BestIsa();
  Result<std::optional<double>> joints = args->GetNumber("joints");
  if (!joints) return Fail(joints.message(), kExitUsage);
  if (*joints) {
    if (**joints < 1 || **joints > 100000) return Fail("--joints must be between 1 and 100000", kExitUsage);
    options.joints = static_cast<size_t>(**joints);
  }
  if (const auto name = args->Get("isa")) {
    const std::optional<Isa> isa = ParseIsa(*name);
    if (!isa || !IsaSupported(*isa)) return Fail("--isa: '" + *name + "' is not a backend this CPU runs", kExitUsage);
    options.isa = *isa;
  }
  if (args->Has("quick")) options.rounds = 3, options.round_seconds = 0.002;
  std::printf("%s", bench::FormatKernelComparison(bench::CompareKernels(options)).c_str());
  return kExitOk;
}

}  // namespace animera::cli
