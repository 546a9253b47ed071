// Hardening of the core: thread pools stop and rethrow, options validate themselves with
// the field and value, messages stay on one line, input files are checked before reading.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <thread>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "helpers.hpp"
#include "hmt/batch.hpp"
#include "hmt/input_file.hpp"
#include "hmt/options.hpp"
#include "hmt/parallel.hpp"

using namespace hmt;

TEST_CASE("parallel_for: a throw stops every thread before its next chunk and is rethrown after the join", "[parallel][errors]") {
  for (int threads : {1, 2, 4}) {
    INFO(threads << " threads");
    const std::size_t n = 64 * 100, grain = 64;
    std::atomic<int> chunks{0};
    CHECK_THROWS_WITH(parallel_for(n, threads, grain,
                                   [&](std::size_t b, std::size_t) {
                                     ++chunks;
                                     if (b == 64 * 3) throw std::runtime_error("chunk 3 failed");
                                     std::this_thread::sleep_for(std::chrono::milliseconds(2));
                                   }),
                      "chunk 3 failed");
    // One thread stops right there; more threads finish the chunk they are in and start no
    // other (each takes 2 ms: the rest of the 100 would take them 100 ms and more).
    if (threads == 1) CHECK(chunks == 4);
    CHECK(chunks < 100 / threads + 4 * threads);
  }
}

TEST_CASE("parallel_for: a cancel flag stops it without an exception", "[parallel]") {
  std::atomic<bool> cancel{false};
  std::atomic<int> chunks{0};
  const bool all = parallel_for(
      6400, 2, 64,
      [&](std::size_t, std::size_t) {
        if (++chunks == 5) cancel = true;
      },
      &cancel);
  CHECK_FALSE(all);
  CHECK(chunks < 100);
  CHECK(parallel_for(640, 2, 64, [](std::size_t, std::size_t) {}, &cancel) == false);
  cancel = false;
  CHECK(parallel_for(640, 2, 64, [](std::size_t, std::size_t) {}, &cancel));
}

TEST_CASE("Steady solver and batch options validate themselves, naming field and value", "[options][errors]") {
  const Transmission<double> t = test::thesis_transmission(true, ConstantEfficiency<double>{0.9, 0.9});
  const auto bad_solver = [&](auto change, const char* message) {
    SolverOptions o;
    change(o);
    CHECK_THROWS_WITH(o.validate(), message);
    CHECK_THROWS_AS(solve_forward(t, 200.0, 0.5, 1.0, Load::engine_torque, 400.0, o), OptionError);
    ForwardBatch in{Load::engine_torque, Eigen::ArrayXd::Constant(3, 200.0), Eigen::ArrayXd::Constant(3, 0.5),
                    Eigen::ArrayXd::Constant(3, 1.0), Eigen::ArrayXd::Constant(3, 400.0)};
    PointTable out;
    BatchOptions b;
    b.solver = o;
    CHECK_THROWS_WITH(evaluate(t, in, out, b), message);
  };
  bad_solver([](SolverOptions& o) { o.max_iterations = 0; }, "SolverOptions.max_iterations = 0: must be 1 to 1000");
  bad_solver([](SolverOptions& o) { o.tolerance = 0.5; }, "SolverOptions.tolerance = 0.5: must be in (0, 0.001]");
  bad_solver([](SolverOptions& o) { o.tolerance = std::nan(""); }, "SolverOptions.tolerance = nan: must be in (0, 0.001]");
  bad_solver([](SolverOptions& o) { o.schedule_rounding = -0.1; }, "SolverOptions.schedule_rounding = -0.1: must be in [0, 0.5]");
  bad_solver([](SolverOptions& o) { o.sign_smoothing.omega = -2; },
             "SolverOptions.sign_smoothing.omega = -2: must be a finite width ≥ 0 [rad/s]");
  bad_solver([](SolverOptions& o) { o.sign_smoothing.dp = INFINITY; },
             "SolverOptions.sign_smoothing.dp = inf: must be a finite width ≥ 0 [Pa]");
  BatchOptions b;
  b.threads = -1;
  CHECK_THROWS_WITH(b.validate(), "BatchOptions.threads = -1: must be 0 (all cores) to 1024");
  b.threads = 0;
  b.min_per_thread = 0;
  CHECK_THROWS_WITH(b.validate(), "BatchOptions.min_per_thread = 0: must be at least 1");
  CHECK_NOTHROW(BatchOptions{}.validate());
  CHECK_NOTHROW(SolverOptions{}.validate());
}

TEST_CASE("Values in messages are quoted and escaped: one line", "[options][errors]") {
  CHECK(quote_value("a\nb\"c\\") == "\"a\\nb\\\"c\\\\\"");
  CHECK(quote_value(std::string("\x1b[2J\t", 5)) == "\"\\x1b[2J\\t\"");
  CHECK(one_line("first\nsecond\n") == "first\\nsecond");
  CHECK(number_text(std::numeric_limits<double>::infinity()) == "inf");
  CHECK(number_text(0.25) == "0.25");
  enum class Colour { red, green };
  constexpr EnumNames<Colour> names[] = {{Colour::red, "red"}, {Colour::green, "green"}};
  CHECK(parse_enum("green", names, "colour") == Colour::green);
  CHECK_THROWS_WITH(parse_enum("Red\n", names, "colour"), "colour = \"Red\\n\": one of \"red\", \"green\"");
  CHECK(std::string(enum_name(Colour::red, names)) == "red");
}

TEST_CASE("Input files: a directory, a device and a file too large are refused with the path", "[io][errors]") {
  namespace fs = std::filesystem;
  std::string text, why;
  CHECK_FALSE(read_input_file("/nonexistent/x.toml", "problem file", 1000, text, why));
  CHECK(why == "/nonexistent/x.toml: cannot open the problem file (no such file)");
  CHECK_FALSE(read_input_file(fs::temp_directory_path().string(), "problem file", 1000, text, why));
  CHECK(why == fs::temp_directory_path().string() + ": is a directory, not a problem file");
  CHECK_FALSE(read_input_file("/dev/zero", "map file", 1000, text, why));
  CHECK(why == "/dev/zero: is not a regular file (a device or a pipe), not a map file");
  const fs::path big = fs::temp_directory_path() / ("hmt_big_" + std::to_string(::getpid()) + ".csv");
  std::ofstream(big) << std::string(5000, 'x');
  CHECK_FALSE(read_input_file(big.string(), "map file", 4000, text, why));
  CHECK(why == big.string() + ": 5 kB is more than the 4 kB this machine's memory allows for a map file");
  CHECK(read_input_file(big.string(), "map file", 5000, text, why));
  CHECK(text.size() == 5000);
  fs::remove(big);
}
