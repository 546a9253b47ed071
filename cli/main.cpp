// hmt — command line of hmtkit.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "hmt/fitting/solver_logging.hpp"
#include "hmt/input_file.hpp"
#include "hmt/kernel.hpp"
#include "hmt/options.hpp"
#include "ranks.hpp"

namespace hmt::cli {

std::uintmax_t input_size_limit() { return memory_budget() / 4; }

}  // namespace hmt::cli

int main(int argc, char** argv) {
  hmt::fitting::quiet_solver_logging();  // Ceres' glog output never reaches the terminal
  // The kernel is chosen at start-up (hmt/kernel.hpp): a bad HMT_ISA ends the run here.
  std::string kernel;
  try {
    kernel = hmt::kernel::describe();
  } catch (const std::exception& e) {
    std::cerr << "hmt: " << hmt::one_line(e.what()) << "\n";
    return hmt::cli::kExitBadInput;
  }
  CLI::App app{"hmtkit: design of hydrostatic-mechanical power split CVTs", "hmt"};
  app.set_version_flag("--version", std::string("hmt ") + HMT_VERSION + " (MPI: " + hmt::cli::mpi_support() +
                                        "; kernel: " + kernel + ")");
  app.require_subcommand(1);
  std::function<int()> run;
  const auto steady = hmt::cli::add_steady(app);
  app.get_subcommand("steady")->callback([&] { run = steady; });
  const auto fit = hmt::cli::add_fit(app);
  app.get_subcommand("fit")->callback([&] { run = fit; });
  const auto size_laws = hmt::cli::add_size_laws(app);
  app.get_subcommand("size-laws")->callback([&] { run = size_laws; });
  const auto optimise = hmt::cli::add_optimise(app);
  app.get_subcommand("optimise")->callback([&] { run = optimise; });
  const auto simulate = hmt::cli::add_simulate(app);
  app.get_subcommand("simulate")->callback([&] { run = simulate; });
  const auto study = hmt::cli::add_study(app);
  app.get_subcommand("study")->callback([&] { run = study; });
  const auto ranges = hmt::cli::add_ranges(app);
  app.get_subcommand("ranges")->callback([&] { run = ranges; });
  const auto sweep = hmt::cli::add_sweep(app);
  app.get_subcommand("sweep")->callback([&] { run = sweep; });
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "hmt: " << hmt::one_line(e.what()) << "\n";
    return hmt::cli::kExitBadInput;
  }
  // Under mpirun: `hmt sweep` splits its designs over the ranks, `hmt optimise` its starts,
  // tooth pairs and layout lattices; any other command runs on rank 0 alone (the others
  // wait), so that files are written once.
  hmt::cli::Ranks& ranks = hmt::cli::Ranks::world();
  // Every rank runs rank 0's kernel, so that files stay bit for bit those of one process.
  if (ranks.size() > 1) {
    const std::vector<std::string> names = ranks.allgather(std::string(hmt::kernel::name()));
    std::string error;
    try {
      if (names[0] != hmt::kernel::name()) hmt::kernel::select(names[0]);
    } catch (const std::exception& e) {
      error = e.what();
    }
    if (ranks.any(!error.empty())) {
      if (!error.empty()) std::cerr << "hmt: MPI rank " << ranks.rank() << " cannot run rank 0's kernel: " << hmt::one_line(error) << "\n";
      ranks.finish();
      return hmt::cli::kExitFailure;
    }
  }
  const std::string command = app.get_subcommands().empty() ? "" : app.get_subcommands().front()->get_name();
  if (ranks.size() > 1 && command != "sweep" && command != "optimise" && command != "optimize") {
    if (ranks.root())
      std::cerr << "hmt " << command << ": runs on MPI rank 0 only (" << ranks.size()
                << " ranks started; hmt sweep and hmt optimise split their work)\n";
    else run = [] { return 0; };
  }
  const auto finish = [&](int code) {
    ranks.finish();
    return code;
  };
  try {
    return finish(run ? run() : hmt::cli::kExitBadInput);
  } catch (const hmt::OptionError& e) {
    std::cerr << "hmt: " << hmt::one_line(e.what()) << "\n";
    return finish(hmt::cli::kExitBadInput);
  } catch (const std::exception& e) {
    std::cerr << "hmt: " << hmt::one_line(e.what()) << "\n";
    return finish(hmt::cli::kExitFailure);
  }
}
