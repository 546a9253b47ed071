// The command line: shipped problems run; each class of bad input exits with
// code 2 and a one-line message naming file, key and value.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {

// Sanitizer builds run the longest tests on fewer cases (as helpers.hpp says).
#ifdef HMT_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

struct Run {
  int code;
  std::string out;  // stdout and stderr
};

// `hmt ARGS` with `env` (variable assignments, or empty) before it; stdout and stderr together.
Run hmt_env(const std::string& env, const std::string& args) {
  const std::string cmd = env + " " + std::string(HMT_BINARY) + " " + args + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = p ? pclose(p) : -1;
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

Run hmt(const std::string& args) { return hmt_env("", args); }

fs::path temp_dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("hmt_cli_test_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

const std::string kValid = R"(circuit = "output_coupled"
[gears]
k_p = 1.0
k_mp = 1.0
k_hm = 1.0
final_drive = 36.5
wheel_radius_m = 0.905
[pump]
displacement_cm3 = 100.0
[pump.loss]
model = "constant"
eta_v = 0.9
eta_hm = 0.9
[motor]
displacement_cm3 = 200.0
[motor.loss]
model = "lossless"
[fluid]
viscosity_Pas = 0.03
density_kgm3 = 870.0
bulk_modulus_Pa = 1.5e9
[engine]
speed_rpm = 2000.0
power_kW = 100.0
[sweep]
mode = "schedule"
points = 11
eps_1_start = 0.1
eps_2_end = 0.0
)";

// `base` with `from` replaced by `to` (or, with `from` empty, `to` appended as a line).
std::string replaced(const std::string& base, const std::string& from, const std::string& to) {
  if (from.empty()) return base + to + "\n";
  const auto i = base.find(from);
  REQUIRE(i != std::string::npos);
  return base.substr(0, i) + to + base.substr(i + from.size());
}

// kValid with one line replaced (or, with `from` empty, one line appended).
std::string variant(const std::string& from, const std::string& to) { return replaced(kValid, from, to); }

fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = temp_dir() / name;
  std::ofstream(p) << text;
  return p;
}

struct Bad {
  const char* what;
  std::string text;
  std::vector<std::string> message;  // substrings of the one-line message
};

// Each bad file, run through `hmt COMMAND FILE`: exit 2 and one line naming the file and the message.
void check_bad_files(const std::string& command, const std::string& stem, const std::vector<Bad>& cases) {
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Bad& b = cases[i];
    INFO(b.what);
    const fs::path f = write(stem + std::to_string(i) + ".toml", b.text);
    const Run r = hmt(command + " " + f.string() + " --no-plot --out-dir " + (temp_dir() / (stem + "out")).string());
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(std::count(r.out.begin(), r.out.end(), '\n') == 1);  // one line
    CHECK(r.out.find(f.string()) != std::string::npos);         // names the file
    for (const auto& m : b.message) CHECK(r.out.find(m) != std::string::npos);
  }
}

}  // namespace

TEST_CASE("hmt steady runs the shipped problems and writes CSV, JSON with the contract fields", "[cli]") {
  for (const char* name : {"thesis_output_coupled", "thesis_input_coupled", "output_coupled_speed_sweep"}) {
    INFO(name);
    const fs::path out = temp_dir() / name;
    const Run r = hmt(std::string("steady ") + HMT_SOURCE_DIR + "/problems/" + name + ".toml --format json --no-plot --out-dir " +
                      out.string());
    CHECK(r.code == 0);
    CHECK(r.out.find("feasible") != std::string::npos);
    const std::string csv = read(out / (std::string(name) + ".csv"));
    const std::string header = csv.substr(0, csv.find('\n'));
    const nlohmann::json j = nlohmann::json::parse(read(out / (std::string(name) + ".json")));
    REQUIRE(j["points"].size() > 10);
    for (const char* field : {"omega_e", "omega_1", "omega_2", "omega_o", "M_e", "M_1", "M_2", "M_o", "eps_1", "eps_2",
                              "dp", "Q", "P_in", "P_out", "P_h", "P_h_ratio", "regime", "eta", "v_kmh", "F_t", "status"}) {
      INFO(field);
      CHECK(std::regex_search(header, std::regex(std::string("(^|,)") + field + "(,|$)")));
      CHECK(j["points"][5].contains(field));
    }
    CHECK(j["inputs"].contains("gears"));
    CHECK(j["summary"]["points"] == j["points"].size());
    // No NaN anywhere in the data: unsolved points have empty/null numbers and a status.
    CHECK(csv.find("nan") == std::string::npos);
    CHECK(csv.find("inf") == std::string::npos);
  }
}

TEST_CASE("Each class of bad input exits with code 2 and names file, key and value", "[cli][errors]") {
  const std::vector<Bad> cases = {
      {"unknown top-level key", variant("", "colour = \"red\""), {"colour = \"red\"", "unknown key"}},
      {"unknown key in a table", variant("k_hm = 1.0", "k_hm = 1.0\nk_hx = 2.0"), {"gears.k_hx = 2", "unknown key"}},
      {"missing key", variant("k_hm = 1.0\n", ""), {"gears.k_hm", "missing"}},
      {"missing table", variant("[fluid]\nviscosity_Pas = 0.03\ndensity_kgm3 = 870.0\nbulk_modulus_Pa = 1.5e9\n", ""),
       {"[fluid]", "missing"}},
      {"wrong type", variant("k_p = 1.0", "k_p = \"one\""), {"gears.k_p = \"one\"", "expected a number"}},
      {"NaN", variant("viscosity_Pas = 0.03", "viscosity_Pas = nan"), {"fluid.viscosity_Pas = nan", "finite"}},
      {"inf", variant("power_kW = 100.0", "power_kW = inf"), {"engine.power_kW = inf", "finite"}},
      {"negative displacement", variant("displacement_cm3 = 100.0", "displacement_cm3 = -100.0"),
       {"pump.displacement_cm3 = -100", "positive"}},
      {"zero displacement", variant("displacement_cm3 = 200.0", "displacement_cm3 = 0.0"),
       {"motor.displacement_cm3 = 0", "positive"}},
      {"singular ratio", variant("k_hm = 1.0", "k_hm = 0.0"), {"gears.k_hm = 0", "singular"}},
      {"no mechanical path", variant("k_mp = 1.0", "k_mp = 0"), {"gears.k_mp = 0", "singular"}},
      {"efficiency above one", variant("eta_v = 0.9", "eta_v = 1.2"), {"pump.loss.eta_v = 1.2", "(0, 1]"}},
      {"unknown loss model", variant("model = \"lossless\"", "model = \"magic\""), {"motor.loss.model = \"magic\"", "expected one of"}},
      {"negative loss coefficient",
       variant("model = \"lossless\"", "model = \"wilson\"\nC_s = -1e-9\nC_v = 2e4\nC_f = 0.05"),
       {"motor.loss.C_s = -1e-09", "negative"}},
      {"sweep outside the displacement range", variant("eps_1_start = 0.1", "eps_1_start = 1.5"),
       {"sweep.eps_1_start = 1.5", "[-1, 1]"}},
      {"speed sweep above top speed",
       variant("mode = \"schedule\"\npoints = 11\neps_1_start = 0.1\neps_2_end = 0.0\n",
               "mode = \"speed\"\npoints = 11\nv_kmh_start = 1.0\nv_kmh_end = 40.0\n"),
       {"sweep.v_kmh_end = 40", "top speed 18.6"}},
      {"too few points", variant("points = 11", "points = 1"), {"sweep.points = 1", "between 2"}},
      {"both power and torque", variant("power_kW = 100.0", "power_kW = 100.0\ntorque_Nm = 400.0"), {"exactly one"}},
      {"ratio of the other circuit", variant("k_mp = 1.0", "k_mp = 1.0\nk_m = 0.5"), {"gears.k_m = 0.5", "not a ratio"}},
      {"malformed TOML", variant("k_p = 1.0", "k_p = = 1.0"), {"bad_19.toml:3:"}},
      {"polynomial without its size", variant("model = \"lossless\"", "model = \"polynomial\"\norder = 2\nQ_100 = 1.0"),
       {"motor.loss.model = \"polynomial\"", "reference_displacement_cm3"}},
      {"polynomial order", variant("model = \"lossless\"", "model = \"polynomial\"\nreference_displacement_cm3 = 28.1\norder = 7"),
       {"motor.loss.order = 7", "1 to 4"}},
      {"polynomial term of a higher order",
       variant("model = \"lossless\"", "model = \"polynomial\"\nreference_displacement_cm3 = 28.1\norder = 1\nM_200 = 1.0"),
       {"motor.loss.M_200 = 1", "unknown key"}},
      {"gap exponent without reference", variant("model = \"lossless\"", "model = \"wilson\"\nC_s = 1e-9\nC_v = 2e4\nC_f = 0.05\ngap_exponent = 0.5"),
       {"motor.loss.gap_exponent = 0.5", "reference_displacement_cm3"}},
      {"gap exponent out of range",
       variant("model = \"lossless\"", "model = \"schloesser\"\nC_s = 1e-9\nC_st = 0\nC_v = 2e4\nC_f = 0.05\nC_h = 50\n"
                                         "reference_displacement_cm3 = 28.1\ngap_exponent = 3"),
       {"motor.loss.gap_exponent = 3", "[0, 1.5]"}},
      {"negative dead volume", variant("model = \"lossless\"", "model = \"mccandlish_dorey\"\nC_s = 1e-9\nV_r = -1\nC_v = 2e4\nC_f = 0.05\nT_c = 1"),
       {"motor.loss.V_r = -1", "negative"}},
  };
  check_bad_files("steady", "bad_", cases);
}

TEST_CASE("The valid base problem of the error tests itself runs", "[cli]") {
  const fs::path f = write("good.toml", kValid);
  const Run r = hmt("steady " + f.string() + " --no-plot --quiet --out-dir " + (temp_dir() / "good_out").string());
  CHECK(r.code == 0);
  CHECK(r.out.empty());
}

TEST_CASE("Missing file and bad options exit with code 2", "[cli][errors]") {
  const Run missing = hmt("steady /nonexistent/problem.toml --no-plot");
  CHECK(missing.code == 2);
  CHECK(missing.out.find("/nonexistent/problem.toml: cannot open") != std::string::npos);
  const Run bad_format = hmt("steady x.toml --format xml");
  CHECK(bad_format.code == 2);
  const Run no_command = hmt("");
  CHECK(no_command.code == 2);
}

TEST_CASE("Without gnuplot the command says so and still writes the data", "[cli]") {
  const fs::path out = temp_dir() / "no_gnuplot";
  const std::string cmd = "env PATH=/nonexistent " + std::string(HMT_BINARY) + " steady " + HMT_SOURCE_DIR +
                          "/problems/thesis_input_coupled.toml --out-dir " + out.string() + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string text;
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) text += buf;
  const int st = p ? pclose(p) : -1;
  CHECK((WIFEXITED(st) && WEXITSTATUS(st) == 0));
  CHECK(text.find("gnuplot not found") != std::string::npos);
  CHECK(fs::exists(out / "thesis_input_coupled.csv"));
  CHECK_FALSE(fs::exists(out / "thesis_input_coupled_drive.png"));
}

TEST_CASE("hmt fit writes the JSON contract and its block drives hmt steady", "[cli][fit]") {
  const std::string map = std::string(HMT_SHARED_DATA_DIR) + "/efficiency-maps/a6vm28_4q_map.csv";
  if (!fs::exists(map)) {
    WARN("skipped: " << map << " not found (CI always has ../shared/data)");
    return;
  }
  const fs::path plots = temp_dir() / "fit_plots";
  // Sanitizer builds: two folds and an order-1 polynomial in the comparison (the same code paths).
  const std::string quick = kSanitized ? " --folds 2 --order 1" : "";
  const Run r = hmt("fit " + map + " --model pourmovahed --unit auto --displacement-cm3 28.1 --format json --compare --out-dir " +
                    plots.string() + quick);
  REQUIRE(r.code == 0);
  const auto brace = r.out.find('{');
  REQUIRE(brace != std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(r.out.substr(brace));
  CHECK(j["model"] == "pourmovahed");
  for (const char* c : {"C_s", "C_st", "C_v", "C_f", "C_h"}) {
    INFO(c);
    CHECK(j["coefficients"][c]["value"].is_number());
    CHECK(j["coefficients"][c]["std_error"].is_number());
  }
  for (const char* k : {"rmse", "cv_rmse"})
    for (const char* e : {"Q_lpm", "M_Nm", "eta_v", "eta_hm", "eta_total"}) {
      INFO(k << "." << e);
      CHECK(j[k][e].is_number());
    }
  CHECK(j["n_points"] == 1763);
  CHECK(j["n_rejected"] == 0);
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    REQUIRE(j["plots"].size() == 2);
    for (const auto& png : j["plots"]) CHECK(fs::file_size(png.get<std::string>()) > 1000);
  }
  // --compare: every model, with its information criteria; the richer model wins on this map.
  REQUIRE(j["compare"].size() == 6);
  CHECK(j["compare"][2]["model"] == "pourmovahed");
  CHECK(j["compare"][2]["aic"].get<double>() < j["compare"][0]["aic"].get<double>());
  CHECK(j["compare"][2]["cv_rmse_eta_total"].get<double>() < j["compare"][0]["cv_rmse_eta_total"].get<double>());
  // The fitted block, pasted into a problem file as [pump.loss], runs.
  std::string problem = kValid;
  const std::string old = "model = \"constant\"\neta_v = 0.9\neta_hm = 0.9\n";
  problem.replace(problem.find(old), old.size(), j["loss_block_toml"].get<std::string>());
  const fs::path f = write("fitted.toml", problem);
  const Run s = hmt("steady " + f.string() + " --no-plot --out-dir " + (temp_dir() / "fitted_out").string());
  CHECK(s.code == 0);
  CHECK(s.out.find("pourmovahed C_s") != std::string::npos);
  // Or written by --out and referenced from the problem file.
  const fs::path block = temp_dir() / "a6vm_loss.toml";
  REQUIRE(hmt("fit " + map + " --model wilson --unit auto --displacement-cm3 28.1 --no-plot --out " + block.string()).code == 0);
  std::string by_file = kValid;
  by_file.replace(by_file.find(old), old.size(), "file = \"a6vm_loss.toml\"\n");
  const Run t = hmt("steady " + write("by_file.toml", by_file).string() + " --no-plot --out-dir " + (temp_dir() / "by_file").string());
  CHECK(t.code == 0);
  CHECK(t.out.find("pourmovahed C_s") != std::string::npos);
  // A broken block file names itself.
  std::ofstream(temp_dir() / "broken_loss.toml") << "model = \"wilson\"\nC_s = 1e-9\n";
  std::string broken = kValid;
  broken.replace(broken.find(old), old.size(), "file = \"broken_loss.toml\"\n");
  const Run u = hmt("steady " + write("broken.toml", broken).string() + " --no-plot");
  CHECK(u.code == 2);
  CHECK(u.out.find("broken_loss.toml") != std::string::npos);
  CHECK(u.out.find("C_v") != std::string::npos);
}

TEST_CASE("hmt fit: each class of bad input exits with code 2 and says why", "[cli][fit][errors]") {
  const fs::path bad_rows = write("bad_rows.csv", "speed_rpm,dp_bar,eps,eta_v,eta_hm\n1000,200,1,1.5,0.9\n1000,200,1,nan,0.9\n");
  const fs::path bad_header = write("bad_header.csv", "rpm,dp_bar,eps,Q_lpm,M_Nm\n1000,200,1,10,50\n");
  struct Bad {
    std::string args;
    std::vector<std::string> message;
  };
  const std::vector<Bad> cases = {
      {"fit " + bad_rows.string() + " --model wilson --unit pump --displacement-cm3 28",
       {":2: rejected: eta_v = 1.5", ":3: rejected: eta_v = nan is not finite", "0 valid rows"}},
      {"fit " + bad_header.string() + " --model wilson --unit pump --displacement-cm3 28", {"bad_header.csv:1", "column 'rpm'"}},
      {"fit /nonexistent.csv --model wilson --unit pump --displacement-cm3 28", {"/nonexistent.csv: cannot open"}},
      {"fit " + bad_rows.string() + " --model wilson --unit pump --displacement-cm3 -5", {"--displacement-cm3 -5", "positive"}},
      {"fit " + bad_rows.string() + " --model magic --unit pump --displacement-cm3 28", {"--model"}},
      {"fit " + bad_rows.string() + " --model wilson --unit sideways --displacement-cm3 28", {"--unit"}},
      {"fit " + bad_rows.string() + " --model wilson --unit pump --displacement-cm3 28 --viscosity-Pas 0", {"--viscosity-Pas 0"}},
  };
  for (const auto& b : cases) {
    INFO(b.args);
    const Run r = hmt(b.args);
    INFO(r.out);
    CHECK(r.code == 2);
    for (const auto& m : b.message) CHECK(r.out.find(m) != std::string::npos);
  }
}

TEST_CASE("Loss blocks of every model drive hmt steady, and a reference displacement scales them", "[cli][scaling]") {
  const std::string blocks[] = {
      "model = \"schloesser\"\nC_s = 4.26e-9\nC_st = 5e-5\nC_v = 23.5e3\nC_f = 0.0537\nC_h = 53.6",
      "model = \"mccandlish_dorey\"\nC_s = 4.26e-9\nV_r = 1.3\nC_v = 23.5e3\nC_f = 0.0537\nT_c = 2.5",
      "model = \"polynomial\"\norder = 2\nreference_displacement_cm3 = 200\nQ_100 = 1.2\nQ_110 = 0.4\nM_000 = 3\nM_100 = 2\nM_020 = 0.4",
  };
  for (std::size_t i = 0; i < std::size(blocks); ++i) {
    INFO(blocks[i]);
    const fs::path f = write("model_" + std::to_string(i) + ".toml", variant("model = \"lossless\"", blocks[i]));
    const fs::path out = temp_dir() / ("model_out_" + std::to_string(i));
    const Run r = hmt("steady " + f.string() + " --no-plot --format json --out-dir " + out.string());
    INFO(r.out);
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / ("model_" + std::to_string(i) + ".json")));
    int ok = 0;
    for (const auto& p : j["points"])
      if (p["status"] == "ok") {
        ++ok;
        const double balance = p["P_in"].get<double>() - p["P_out"].get<double>() - p["P_loss"].get<double>();
        CHECK(std::abs(balance) <= 1e-9 * p["P_in"].get<double>());
        CHECK(p["L_leak_2"].get<double>() >= 0.0);
      }
    CHECK(ok >= 8);
  }
  // The same Schlösser block fitted at 50 cm³/rev with clearances fixed (g = 0): the 200 cm³/rev
  // motor keeps the small unit's leakage, so it leaks less than under full similarity.
  const auto leak = [&](const std::string& extra, const char* tag) {
    const fs::path f = write(std::string("scaled_") + tag + ".toml",
                             variant("model = \"lossless\"", "model = \"schloesser\"\nC_s = 4.26e-9\nC_st = 0\nC_v = 23.5e3\n"
                                                             "C_f = 0.0537\nC_h = 53.6\n" + extra));
    const fs::path out = temp_dir() / (std::string("scaled_out_") + tag);
    const Run r = hmt("steady " + f.string() + " --no-plot --format json --out-dir " + out.string());
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / (std::string("scaled_") + tag + ".json")));
    return j["points"][5]["L_leak_2"].get<double>();
  };
  const double similar = leak("", "none"), same = leak("reference_displacement_cm3 = 50\n", "similar");
  const double fixed_gap = leak("reference_displacement_cm3 = 50\ngap_exponent = 0\n", "fixed");
  CHECK_THAT(same, Catch::Matchers::WithinRel(similar, 1e-9));  // g = 1 is what the dimensionless form does anyway
  CHECK(fixed_gap < 0.5 * similar);
}

TEST_CASE("hmt size-laws fits the catalogue, and refuses bad files", "[cli][data]") {
  const std::string path = std::string(HMT_SHARED_DATA_DIR) + "/efficiency-maps/ivanokhotnikov_effmap_catalogue_data.csv";
  if (!fs::exists(path)) {
    WARN("skipped: " << path << " not found (CI always has ../shared/data)");
    return;
  }
  const Run r = hmt("size-laws " + path + " --format json --no-plot");
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK(j["n_entries"] == 207);
  // Measured (README): pumps n ∝ V^-0.217 ± 0.013, motors V^-0.297 ± 0.023; mass ∝ V^0.97, V^1.04.
  CHECK(j["laws"]["pump"]["speed"]["exponent"].get<double>() == Approx(-0.217).margin(0.03));
  CHECK(j["laws"]["motor"]["speed"]["exponent"].get<double>() == Approx(-0.297).margin(0.05));
  CHECK(j["laws"]["pump"]["mass"]["exponent"].get<double>() == Approx(0.970).margin(0.06));
  CHECK(j["laws"]["motor"]["mass"]["exponent"].get<double>() == Approx(1.039).margin(0.08));
  CHECK(j["laws"]["pump"]["speed"]["r2"].get<double>() > 0.6);

  const fs::path bad = write("catalogue_bad.csv", "type,manufacturer,displacement,speed,mass\nPump,A,28,4000,20\n"
                                                  "Pump,B,-5,4000,20\nValve,C,28,4000,20\nMotor,D,28,abc,20\n");
  const Run rb = hmt("size-laws " + bad.string() + " --no-plot");
  CHECK(rb.code == 2);
  CHECK(rb.out.find(bad.string() + ":3: rejected: displacement = -5 must be positive") != std::string::npos);
  CHECK(rb.out.find(bad.string() + ":4: rejected: type = 'Valve'") != std::string::npos);
  CHECK(rb.out.find(bad.string() + ":5: rejected: speed = 'abc' is not a number") != std::string::npos);
  CHECK(rb.out.find("too few for a power law") != std::string::npos);
  const fs::path nohead = write("catalogue_nohead.csv", "type,displacement,speed\nPump,28,4000\n");
  const Run rh = hmt("size-laws " + nohead.string() + " --no-plot");
  CHECK(rh.code == 2);
  CHECK(rh.out.find(":1: header has no column 'manufacturer'") != std::string::npos);
}

namespace {
// A small design problem on the thesis output-coupled machine (embedded tables), for the
// command-line tests; variant_design() replaces one line.
const std::string kDesign = R"(name = "test design"
circuit = "output_coupled"
[gears]
k_p = 1.0
lockup_ratio = 1.0
k_hm = 1.0
final_drive = 36.5
wheel_radius_m = 0.905
[pump]
displacement_cm3 = 100.0
[pump.loss]
model = "pourmovahed"
C_s = 4.26e-9
C_st = 0.0
C_v = 23.5e3
C_f = 53.7e-3
C_h = 53.6
[motor]
displacement_cm3 = 200.0
[motor.loss]
model = "pourmovahed"
C_s = 4.26e-9
C_st = 0.0
C_v = 23.5e3
C_f = 53.7e-3
C_h = 53.6
[fluid]
viscosity_Pas = 0.02784
density_kgm3 = 870.0
bulk_modulus_Pa = 1.7e9
[engine]
speed_rpm = 2000.0
power_kW = 100.0
[design]
lockup_ratio = { min = 0.4, max = 2.0 }
motor_displacement_cm3 = { min = 40, max = 250 }
[duty]
points = [ { v_kmh = 5, F_kN = 35, weight = 0.5 }, { v_kmh = 10, F_kN = 20, weight = 0.5 } ]
[requirements]
dp_max_bar = 420
unit_speed_law = "catalogue"
)";

std::string variant_design(const std::string& from, const std::string& to) { return replaced(kDesign, from, to); }
}  // namespace

TEST_CASE("hmt optimise writes the JSON contract, and Ipopt and NLopt agree", "[cli][design]") {
  const fs::path f = write("design.toml", kDesign);
  double objective[2], smoothed[2];
  bool kinks[2] = {false, false};
  int k = 0;
  for (const char* solver : {"ipopt", "nlopt:LD_SLSQP"}) {
    const Run r = hmt("optimise " + f.string() + " --solver " + solver + " --seed 3 --starts 2 --format json --quiet --no-plot --out-dir " +
                      (temp_dir() / "design_out").string());
    INFO(r.out);
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(r.out);
    for (const char* key : {"status", "solver", "objective", "baseline_objective", "design", "constraints", "evaluations",
                            "gradient_evaluations", "wall_s", "evaluator_s"})
      CHECK(j.contains(key));
    CHECK(j["evaluator_s"].get<double>() > 0);
    CHECK(j["evaluator_s"].get<double>() <= j["wall_s"].get<double>());
    CHECK(j["status"] == "success");
    CHECK(j["design"].contains("lockup_ratio"));
    CHECK(j["design"].contains("motor_displacement_cm3"));
    CHECK(j["design"]["k_p"] == 1.0);
    for (const auto& c : j["constraints"]) {
      CHECK((c["sense"] == "<=" || c["sense"] == ">="));
      CHECK(c.contains("active"));
      CHECK(c["satisfied"] == true);
    }
    CHECK(j["objective"].get<double>() <= j["baseline_objective"].get<double>() + 1e-9);
    // objective is the exact model's optimum, polished from the smoothed one: no worse there.
    CHECK(j["objective"].get<double>() <= j["exact_model"]["smoothed_optimum_exact_objective"].get<double>() * (1 + 1e-12));
    CHECK(j["objective_exact_model"] == j["objective"]);
    kinks[k] = !j["exact_model"]["kinks"].empty();
    smoothed[k] = j["objective_smoothed"].get<double>();
    objective[k++] = j["objective"].get<double>();
  }
  CHECK(smoothed[0] == Approx(smoothed[1]).epsilon(1e-5));
  // On the exact model the solvers agree as closely where the optimum is smooth; on a kink
  // (reported) the exact optimum is not unique to first order: 1e-3.
  CHECK(objective[0] == Approx(objective[1]).epsilon(kinks[0] || kinks[1] ? 1e-3 : 1e-5));
}

TEST_CASE("hmt optimise: infeasible problems are diagnosed with exit 3, bad files with exit 2", "[cli][design][errors]") {
  {
    const fs::path f = write("design_infeasible.toml", variant_design("dp_max_bar = 420", "dp_max_bar = 50"));
    const Run r = hmt("optimise " + f.string() + " --format json --no-plot --out-dir " + (temp_dir() / "design_out").string());
    CHECK(r.code == 3);
    const nlohmann::json j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
    CHECK(j["status"] == "infeasible");
    REQUIRE(j["diagnosis"].size() > 0);
    CHECK(j["diagnosis"][0].get<std::string>().find("dp[") != std::string::npos);
  }
  const std::vector<Bad> cases = {
      {"unknown design variable", variant_design("[design]", "[design]\nk_xx = { min = 1, max = 2 }"), {"design.k_xx", "unknown key"}},
      {"min above max", variant_design("{ min = 0.4, max = 2.0 }", "{ min = 2.0, max = 0.4 }"), {"design.lockup_ratio.max = 0.4", "above min"}},
      {"start outside bounds", variant_design("{ min = 0.4, max = 2.0 }", "{ min = 0.4, max = 2.0, start = 3.0 }"),
       {"design.lockup_ratio.start = 3", "outside"}},
      {"no free variable", variant_design("lockup_ratio = { min = 0.4, max = 2.0 }\nmotor_displacement_cm3 = { min = 40, max = 250 }\n", ""),
       {"no free variable"}},
      {"redundant ratios",
       variant_design("[design]", "[design]\nk_hm = { min = 0.3, max = 3 }\nfinal_drive = { min = 20, max = 50 }"),
       {"design.final_drive", "changes nothing"}},
      {"ratio of the other circuit", variant_design("[design]", "[design]\nk_m = { min = 0.3, max = 3 }"), {"design.k_m", "not a ratio"}},
      {"negative weight", variant_design("weight = 0.5 }, {", "weight = -0.5 }, {"), {"duty.points[1].weight = -0.5", "negative"}},
      {"duty missing", variant_design("[duty]\npoints = [ { v_kmh = 5, F_kN = 35, weight = 0.5 }, { v_kmh = 10, F_kN = 20, weight = 0.5 } ]\n", ""),
       {"missing table [duty]"}},
      {"zero speed duty point", variant_design("v_kmh = 5,", "v_kmh = 0,"), {"duty.points[1].v_kmh = 0", "positive"}},
      {"NaN in a duty point", variant_design("F_kN = 35", "F_kN = nan"), {"duty.points[1].F_kN = nan", "finite"}},
      {"unknown speed law", variant_design("unit_speed_law = \"catalogue\"", "unit_speed_law = \"magic\""),
       {"requirements.unit_speed_law = \"magic\"", "expected one of"}},
      {"lockup band reversed", variant_design("dp_max_bar = 420", "dp_max_bar = 420\nlockup_kmh_min = 12\nlockup_kmh_max = 6"),
       {"requirements.lockup_kmh_max = 6", "above lockup_kmh_min"}},
      {"base and tables", variant_design("name = \"test design\"", "name = \"x\"\nbase = \"thesis_output_coupled.toml\""),
       {"circuit", "either by base"}},
  };
  check_bad_files("optimise", "bad_design_", cases);
  const fs::path f = write("design_ok.toml", kDesign);
  const Run r = hmt("optimise " + f.string() + " --solver nlopt:NO_SUCH --no-plot --out-dir " + (temp_dir() / "design_out").string());
  CHECK(r.code == 2);
  CHECK(r.out.find("not an NLopt algorithm") != std::string::npos);
}

TEST_CASE("Every shipped design problem: Ipopt and NLopt reach the same optimum, no worse than the base", "[cli][design][problems]") {
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(HMT_SOURCE_DIR) / "problems")) {
    const std::string name = e.path().filename().string();
    if (name.size() < 12 || name.substr(name.size() - 12) != "_design.toml") continue;
    // Layout designs ([topology]) search tooth counts by enumeration: their own tests.
    const std::string text = read(e.path());
    if (text.find("objective = \"shift_targets\"") != std::string::npos || text.find("objective = \"duty_loss\"") != std::string::npos) continue;
    // Sanitizer builds: two of them (the same code paths).
    if (kSanitized && name != "thesis_output_coupled_design.toml" && name != "wheel_loader_design.toml") continue;
    ++n;
    double obj[2], smoothed[2];
    bool kinked = false;
    for (int k = 0; k < 2; ++k) {
      const Run r = hmt("optimise " + e.path().string() + " --solver " + (k ? "nlopt" : "ipopt") +
                        " --format json --quiet --no-plot --out-dir " + (temp_dir() / "shipped").string());
      INFO(name << " " << (k ? "nlopt" : "ipopt") << ": " << r.out.substr(0, 400));
      REQUIRE(r.code == 0);
      const nlohmann::json j = nlohmann::json::parse(r.out);
      CHECK(j["status"] == "success");
      obj[k] = j["objective"].get<double>();
      // Duty designs: the exact model's optimum, polished from the smoothed one (cycle designs
      // run the model their file states, without a smoothed stand-in).
      smoothed[k] = j.contains("objective_smoothed") ? j["objective_smoothed"].get<double>() : obj[k];
      if (j.contains("exact_model")) {
        kinked = kinked || !j["exact_model"]["kinks"].empty();
        CHECK(obj[k] <= j["exact_model"]["smoothed_optimum_exact_objective"].get<double>() * (1 + 1e-12));
      }
      // Never worse than the base design (which may itself violate a requirement).
      if (!j["baseline_objective"].is_null()) CHECK(obj[k] <= j["baseline_objective"].get<double>() * (1 + 1e-9));
    }
    INFO(name);
    CHECK(smoothed[0] == Approx(smoothed[1]).epsilon(1e-4));  // stated tolerance: 1e-4 relative
    // The exact model's optimum: as close where it is smooth; on a reported kink 1e-3.
    CHECK(obj[0] == Approx(obj[1]).epsilon(kinked ? 1e-3 : 1e-4));
  }
  CHECK(n >= (kSanitized ? 2 : 6));
}

namespace {
// Every number token of a JSON text: none may be NaN or infinite (JSON has neither).
bool has_non_finite_token(const std::string& text) {
  return std::regex_search(text, std::regex(R"((^|[^A-Za-z_"])(nan|NaN|-?inf|-?Infinity)([^A-Za-z_"]|$))"));
}
int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }
}  // namespace

TEST_CASE("Bad input anywhere: one-line messages, directories, devices, sizes, unwritable outputs", "[cli][errors]") {
  // A value with a newline is echoed escaped: the message stays on one line.
  {
    const fs::path f = write("newline.toml", variant("", "colour = \"red\\nand blue\""));
    const Run r = hmt("steady " + f.string() + " --no-plot");
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.find("colour = \"red\\nand blue\": unknown key") != std::string::npos);
  }
  // A directory or a device given as the file says so.
  {
    const Run r = hmt("steady " + temp_dir().string() + " --no-plot");
    CHECK(r.code == 2);
    CHECK(r.out == "hmt steady: " + temp_dir().string() + ": is a directory, not a problem file\n");
    const Run d = hmt("optimise /dev/zero --no-plot");
    CHECK(d.code == 2);
    CHECK(d.out == "hmt optimise: /dev/zero: is not a regular file (a device or a pipe), not a design problem file\n");
    const Run m = hmt("fit " + temp_dir().string() + " --model wilson --unit pump --displacement-cm3 28 --no-plot");
    CHECK(m.code == 2);
    CHECK(m.out.find(": is a directory, not a map file") != std::string::npos);
    // A loss block file that is a device.
    const Run l = hmt("steady " +
                      write("device_loss.toml", variant("model = \"constant\"\neta_v = 0.9\neta_hm = 0.9", "file = \"/dev/zero\"")).string() +
                      " --no-plot");
    CHECK(l.code == 2);
    CHECK(lines(l.out) == 1);
    CHECK(l.out.find("pump.loss.file = \"/dev/zero\": /dev/zero: is not a regular file") != std::string::npos);
  }
  // Option ranges print readable bounds.
  {
    const Run r = hmt("steady x.toml --threads -1");
    CHECK(r.code == 2);
    CHECK(r.out == "hmt: --threads: Value -1 not in range 0 to 1024\n");
    CHECK(r.out.find("e+308") == std::string::npos);
  }
  // A file that cannot be written: exit 1 with the path.
  {
    const fs::path f = write("good_unwritable.toml", kValid);
    const fs::path file_as_dir = write("not_a_dir", "x");
    const Run r = hmt("steady " + f.string() + " --no-plot --out-dir " + file_as_dir.string());
    CHECK(r.code == 1);
    CHECK(r.out == "hmt steady: --out-dir " + file_as_dir.string() + ": cannot create the output folder\n");
    const Run o = hmt("optimise " + write("design_unwritable.toml", kDesign).string() + " --no-plot --quiet --out-dir " +
                      file_as_dir.string());
    CHECK(o.code == 1);
    CHECK(o.out.find(file_as_dir.string()) != std::string::npos);
  }
  // A sweep larger than the memory there is: refused with its size before anything is allocated.
  {
    const fs::path f = write("huge.toml", variant("points = 11", "points = 10000000"));
    const Run r = hmt_env("HMT_MEMORY_LIMIT_MB=100", "steady " + f.string() + " --no-plot");
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.find("sweep.points = 10000000: the sweep needs 3.0 GB of memory, 100 MB are available") != std::string::npos);
    // A map file larger than a quarter of it.
    const fs::path big = write("big_map.csv", "speed_rpm,dp_bar,eps,Q_lpm,M_Nm\n" + std::string(40'000'000, '#') + "\n");
    const Run m = hmt_env("HMT_MEMORY_LIMIT_MB=100", "fit " + big.string() + " --model wilson --unit pump --displacement-cm3 28 --no-plot");
    CHECK(m.code == 2);
    CHECK(m.out.find(big.string() + ": 40 MB is more than the 25 MB this machine's memory allows for a map file") != std::string::npos);
    fs::remove(big);
  }
}


TEST_CASE("hmt fit on a map of extreme cells names the rows and the reason, and no solver log reaches the terminal", "[cli][fit][errors]") {
  std::string text = "speed_rpm,dp_bar,eps,Q_lpm,M_Nm\n";
  for (int rpm : {500, 1000, 1500, 2000, 2500})
    for (int bar : {50, 100, 200, 300}) text += std::to_string(rpm) + "," + std::to_string(bar) + ",1," + std::to_string(rpm * 0.027) + ",0\n";
  text += "1e300,100,1,27,40\n-1e308,1e308,1,nan,inf\n";
  const fs::path f = write("extreme_map.csv", text);
  const Run r = hmt("fit " + f.string() + " --model wilson --unit pump --displacement-cm3 28 --no-plot --residuals efficiency");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(r.out.find(f.string() + ":22: rejected: speed_rpm = 1e300 outside the physical range [-60000, 60000]") != std::string::npos);
  CHECK(r.out.find(f.string() + ":23: rejected:") != std::string::npos);
  CHECK(r.out.find("the fit failed from every one of its 3 starts (Ceres FAILURE: Residual and Jacobian evaluation failed.)") !=
        std::string::npos);
  CHECK(r.out.find("20 rows have a measured flow or torque of 0, so their efficiencies are infinite (lines 2, 3, 4, 5, 6, …)") !=
        std::string::npos);
  // Nothing of Ceres' own logging.
  CHECK(r.out.find("WARNING") == std::string::npos);
  CHECK(r.out.find(".cc:") == std::string::npos);
  CHECK(lines(r.out) == 3);
}

TEST_CASE("No JSON output holds a NaN or infinite token, and every null comes with a status", "[cli][errors]") {
  const fs::path out = temp_dir() / "json_tokens";
  std::vector<std::string> texts;
  // A steady sweep with a singular point (all its numbers null, status "singular").
  REQUIRE(hmt("steady " + std::string(HMT_SOURCE_DIR) + "/problems/thesis_output_coupled.toml --format json --no-plot --quiet --out-dir " +
              out.string()).code == 0);
  const std::string steady = read(out / "thesis_output_coupled.json");
  const nlohmann::json js = nlohmann::json::parse(steady);
  REQUIRE(js["points"][0]["status"] == "singular");
  CHECK(js["points"][0]["dp"].is_null());
  for (const auto& p : js["points"])
    for (const auto& [k, v] : p.items())
      if (v.is_null()) CHECK(p["status"] != "ok");
  texts.push_back(steady);
  // An infeasible design problem (objective of unsolved points null, status infeasible).
  const Run o = hmt("optimise " + write("design_tokens.toml", variant_design("dp_max_bar = 420", "dp_max_bar = 50")).string() +
                    " --format json --no-plot --out-dir " + out.string());
  CHECK(o.code == 3);
  texts.push_back(o.out.substr(o.out.find('{')));
  // A fit without cross-validation (null errors with cv_status).
  const std::string map = std::string(HMT_SHARED_DATA_DIR) + "/efficiency-maps/a6vm28_4q_map.csv";
  if (fs::exists(map)) {
    const Run f = hmt("fit " + map + " --model polynomial --order 1 --unit auto --displacement-cm3 28.1 --folds 0 --format json --no-plot");
    REQUIRE(f.code == 0);
    const std::string t = f.out.substr(f.out.find('{'));
    const nlohmann::json jf = nlohmann::json::parse(t);
    CHECK(jf["cv_rmse"]["eta_total"].is_null());
    CHECK(jf["cv_status"] == "not run: --folds 0");
    for (const auto& [k, c] : jf["coefficients"].items())
      if (c["std_error"].is_null()) CHECK(c.contains("std_error_status"));
    texts.push_back(t);
  }
  for (const auto& t : texts) CHECK_FALSE(has_non_finite_token(t));
}

TEST_CASE("No text report nor CSV or JSON file of the shipped problems holds a non-finite number", "[cli][errors]") {
  // Every command on shipped problems of its kind, its text report and every file it writes:
  // where there is no number a report prints "-", a CSV leaves the cell empty, JSON has null.
  struct Case {
    const char* command;
    const char* problem;
    const char* options;
  };
  const Case cases[] = {
      {"steady", "thesis_input_coupled", ""},
      {"steady", "thesis_output_coupled", ""},
      {"steady", "output_coupled_speed_sweep", ""},
      {"steady", "tractor_four_range_topology", ""},
      {"steady", "mathworks_cvt_4range_topology", ""},
      {"ranges", "tractor_two_range_topology", ""},
      {"ranges", "compound_two_range_topology", ""},
      {"ranges", "wheel_loader_four_range_topology", ""},
      {"study power-range", "thesis_power_range", ""},
      {"study working-cycle", "thesis_working_cycle", ""},
      {"simulate", "thesis_scenario_1", ""},
      {"simulate", "thesis_scenario_2", ""},
      {"simulate", "sort1_bus", ""},
      {"simulate", "sort1_bus", "--method quasi_static --strategy operating_line"},
      {"simulate", "wheel_loader_short_loading", "--method quasi_static"},
      {"sweep", "thesis_output_coupled_design", "--points 16 --threads 1"},
  };
  for (const Case& c : cases) {
    INFO(c.command << " " << c.problem << " " << c.options);
    for (const std::string format : {"", "json"}) {
      const fs::path out = temp_dir() / ("finite_" + std::string(c.problem) + "_" + format);
      fs::remove_all(out);
      const Run r = hmt(std::string(c.command) + " " + HMT_SOURCE_DIR + "/problems/" + c.problem + ".toml " + c.options +
                        (format.empty() ? "" : " --format " + format) + (std::string(c.command).rfind("study", 0) == 0 ? "" : " --no-plot") +
                        " --out-dir " + out.string());
      INFO(r.out.substr(0, 2000));
      REQUIRE(r.code == 0);
      CHECK_FALSE(has_non_finite_token(r.out));
      int files = 0;
      for (const auto& e : fs::directory_iterator(out)) {
        const std::string ext = e.path().extension().string();
        if (ext != ".csv" && ext != ".json" && ext != ".txt") continue;
        INFO(e.path().filename().string());
        CHECK_FALSE(has_non_finite_token(read(e.path())));
        ++files;
      }
      CHECK(files > 0);
    }
  }
}

TEST_CASE("The same input and thread count give byte-identical CSV and JSON", "[cli][determinism]") {
  const std::string problem = std::string(HMT_SOURCE_DIR) + "/problems/output_coupled_speed_sweep.toml";
  std::string csv[2], json[2], opt[2], fit[2];
  for (int k = 0; k < 2; ++k) {
    const fs::path out = temp_dir() / ("determinism_" + std::to_string(k));
    REQUIRE(hmt("steady " + problem + " --format json --threads 2 --no-plot --quiet --out-dir " + out.string()).code == 0);
    csv[k] = read(out / "output_coupled_speed_sweep.csv");
    json[k] = read(out / "output_coupled_speed_sweep.json");
    const Run o = hmt("optimise " + write("design_det.toml", kDesign).string() + " --starts 2 --format json --no-plot --quiet --out-dir " +
                      out.string());
    REQUIRE(o.code == 0);
    nlohmann::json j = nlohmann::json::parse(o.out);
    j.erase("wall_s");  // the two fields that are measurements of the machine
    j.erase("evaluator_s");
    opt[k] = j.dump();
    const std::string map = std::string(HMT_SHARED_DATA_DIR) + "/efficiency-maps/a6vm28_4q_map.csv";
    if (fs::exists(map)) {
      const Run f = hmt("fit " + map + " --model pourmovahed --unit auto --displacement-cm3 28.1 --format json --no-plot");
      REQUIRE(f.code == 0);
      fit[k] = f.out;
    }
  }
  CHECK(csv[0].size() > 1000);
  CHECK(csv[0] == csv[1]);
  CHECK(json[0] == json[1]);
  CHECK(opt[0] == opt[1]);
  CHECK(fit[0] == fit[1]);
}

TEST_CASE("Every kernel gives the files of the default one byte for byte from hmt steady and sweep and optimise and simulate", "[cli][kernel]") {
  // HMT_ISA forces a kernel; no kernel contracts multiply-adds and a lane equals the scalar
  // path, so the numbers, and the files, are the same: duty and cycle designs swept in lanes
  // of each width among them.
  const std::string dir = std::string(HMT_SOURCE_DIR) + "/problems/";
  const auto files = [&](const std::string& env, const std::string& tag) {
    const fs::path out = temp_dir() / ("kernel_" + tag);
    fs::remove_all(out);
    const std::string o = " --no-plot --quiet --threads 2 --out-dir " + out.string();
    const Run v = hmt_env(env, "--version");
    REQUIRE(v.code == 0);
    REQUIRE(hmt_env(env, "steady " + dir + "output_coupled_speed_sweep.toml --format json" + o).code == 0);
    REQUIRE(hmt_env(env, "sweep " + dir + "thesis_output_coupled_design.toml --method sobol --points 96 --seed 5" + o).code == 0);
    const Run opt = hmt_env(env, "optimise " + dir + "thesis_output_coupled_design.toml --starts 2 --format json" + o);
    REQUIRE(opt.code == 0);
    nlohmann::json j = nlohmann::json::parse(opt.out);
    j.erase("wall_s");
    j.erase("evaluator_s");
    REQUIRE(hmt_env(env, "simulate " + dir + "sort1_bus.toml" + o).code == 0);
    REQUIRE(hmt_env(env, "sweep " + dir + "wheel_loader_cycle_design.toml --method sobol --points 20 --seed 2" + o).code == 0);
    return std::vector<std::string>{v.out, read(out / "output_coupled_speed_sweep.csv"), read(out / "output_coupled_speed_sweep.json"),
                                    read(out / "thesis_output_coupled_design_sweep.csv"), j.dump(), read(out / "sort1_bus.csv"),
                                    read(out / "wheel_loader_cycle_design_sweep.csv")};
  };
  const std::vector<std::string> base = files("", "default");
  int ran = 0;
  for (const std::string isa : {"sse2", "avx2", "avx512", "native"}) {
    INFO("HMT_ISA=" << isa);
    if (hmt_env("HMT_ISA=" + isa, "--version").code != 0) continue;  // this CPU cannot run it (said so, exit 2)
    ++ran;
    const std::vector<std::string> forced = files("HMT_ISA=" + isa, isa);
    CHECK(forced[0].find("kernel: " + isa + " ") != std::string::npos);
    for (std::size_t k = 1; k < base.size(); ++k) {
      INFO("file " << k);
      CHECK(forced[k].size() > 100);
      CHECK(forced[k] == base[k]);
    }
  }
  CHECK(ran >= 1);
  // An unknown kernel: a one-line error and exit 2.
  const Run bad = hmt_env("HMT_ISA=avx9", "--version");
  CHECK(bad.code == 2);
  CHECK(bad.out.rfind("hmt: HMT_ISA = \"avx9\": must be ", 0) == 0);
  CHECK(std::count(bad.out.begin(), bad.out.end(), '\n') == 1);
}

TEST_CASE("hmt optimise shares a layout lattice among processes for Ipopt and gives the result of one", "[cli][design][layout]") {
  // Ipopt's runs go one at a time in a process (MUMPS keeps global state), so on two threads
  // a layout search forks a second process for half the lattice: the same JSON, bit for bit.
  const std::string src = read(std::string(HMT_SOURCE_DIR) + "/problems/tractor_four_range_design.toml");
  // Three sun sizes each about the start's (27 lattice points), for a short test.
  std::string small = src;
  for (const auto& [name, range] : {std::pair<std::string, std::string>{"PG1", "min = 33, max = 45"}, {"PG2", "min = 45, max = 57"},
                                    {"PG3", "min = 21, max = 33"}}) {
    const std::string from = "name = \"planetary." + name + ".z_sun\", min = 21, max = 81";
    const std::size_t at = small.find(from);
    REQUIRE(at != std::string::npos);
    small.replace(at, from.size(), "name = \"planetary." + name + ".z_sun\", " + range);
  }
  const fs::path f = write("four_range_small.toml", small);
  nlohmann::json j[2];
  for (int t = 1; t <= 2; ++t) {
    const fs::path out = temp_dir() / ("layout_procs_" + std::to_string(t));
    const Run r = hmt("optimise " + f.string() + " --solver ipopt --threads " + std::to_string(t) +
                      " --format json --no-plot --quiet --out-dir " + out.string());
    INFO(r.out);
    REQUIRE(r.code == 0);
    j[t - 1] = nlohmann::json::parse(read(out / "four_range_small_optimum.json"));
    j[t - 1].erase("wall_s");
    j[t - 1].erase("evaluator_s");
    j[t - 1]["search"].erase("wall_s");
    j[t - 1]["search"].erase("threads");
  }
  CHECK(j[0]["search"]["combinations"].get<int>() >= 4);
  CHECK(j[0] == j[1]);
  CHECK(j[0]["status"] == "success");
}

// ---- hmt simulate ----

namespace {

// The machine of kValid (its tables up to [engine]) with a dynamic engine, vehicle, loop and cycle.
const std::string kCycle = kValid.substr(0, kValid.find("[engine]")) + R"([engine]
speed_rpm = 2000.0
max_power_kW = 110.0
max_power_rpm = 2200.0
max_torque_rpm = 1400.0
motoring_Nm = 30.0
[vehicle]
mass_kg = 8000.0
rolling_resistance = 0.02
[hydraulics]
line_volume_L = 1.0
[simulation]
t_end_s = 5.0
step_s = 0.01
[cycle]
load_kN = 3.0
eps_1 = [[0.0, 0.3], [2.0, 0.6]]
)";

std::string variant_cycle(const std::string& from, const std::string& to) { return replaced(kCycle, from, to); }

}  // namespace

TEST_CASE("hmt simulate runs the shipped cycle problems: JSON totals with the contract fields, the audit closing", "[cli][simulate]") {
  // Every problem file with a [cycle] table: the energy audit closes to 1e-4 on each.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(HMT_SOURCE_DIR) / "problems"))
    if (e.path().extension() == ".toml" && read(e.path()).find("\n[cycle]") != std::string::npos)
      names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  REQUIRE(names.size() >= 10);
  // Under the sanitizers (CI time) the problems that cover the code paths: a bus with its fuel
  // map, the hill start, the reversing loader, the slipping tractor, a thesis schedule.
  const std::vector<std::string> sanitized = {"sort1_bus", "hill_start_bus", "wheel_loader_short_loading", "tractor_field_pass",
                                              "thesis_scenario_1"};
  for (const std::string& name_s : names) {
    if (kSanitized && std::find(sanitized.begin(), sanitized.end(), name_s) == sanitized.end()) continue;
    const char* name = name_s.c_str();
    const bool trace = read(fs::path(HMT_SOURCE_DIR) / "problems" / (name_s + ".toml")).find("\ntrace = ") != std::string::npos;
    INFO(name);
    const fs::path out = temp_dir() / (std::string("sim_") + name);
    const Run r = hmt(std::string("simulate ") + HMT_SOURCE_DIR + "/problems/" + name + ".toml --format json --no-plot --quiet --out-dir " +
                      out.string());
    INFO(r.out);
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / (std::string(name) + ".json")));
    const nlohmann::json& t = j["totals"];
    for (const char* f : {"t_end_s", "E_engine_J", "E_out_J", "E_loss_J", "losses", "eta_cycle", "energy_balance_error",
                          "distance_m", "dp_max_bar", "steps", "wall_s"}) {
      INFO(f);
      CHECK(t.contains(f));
    }
    CHECK(std::abs(t["energy_balance_error"].get<double>()) < 1e-4);
    CHECK(t["E_engine_J"].get<double>() > 0);
    CHECK(t["eta_cycle"].get<double>() > 0);
    CHECK(t["eta_cycle"].get<double>() < 1);
    double sum = 0;
    for (const auto& [k, v] : t["losses"].items()) {
      INFO(k);
      CHECK(v.get<double>() >= -1e-6 * t["E_engine_J"].get<double>());
      sum += v.get<double>();
    }
    CHECK(std::abs(sum - t["E_loss_J"].get<double>()) < 1e-9 * t["E_engine_J"].get<double>());
    // The new totals: path length and net displacement, the brakes against the drive, the
    // energy driven back into the engine, and the step error estimate.
    CHECK(t["distance_m"].get<double>() >= std::abs(t["net_distance_m"].get<double>()) - 1e-9);
    CHECK(t["E_brake_driving_J"].get<double>() >= 0);
    CHECK(t["E_brake_driving_J"].get<double>() <= t["losses"]["brakes"].get<double>() + 1e-6);
    CHECK(t["E_engine_back_J"].get<double>() >= 0);
    if (t["method"] == "dynamic") {
      REQUIRE(t["step_error_estimate"].is_number());
      CHECK(t["step_error_estimate"].get<double>() < 1e-3);
    } else {
      CHECK(t["step_error_estimate"].is_null());  // quasi-static: no time step to halve
    }
    if (trace) {
      for (const char* f : {"trace_distance_m", "speed_error_rms_kmh", "speed_error_max_kmh", "speed_error_rms_following_kmh",
                            "rollback_m", "limited"})
        CHECK(t.contains(f));
      CHECK(t["speed_error_rms_kmh"].get<double>() < 2.0);  // the driver follows every shipped trace
      // The driver's aims (issue 24): no brakes against the drive — at most 1 % of the brake
      // energy, or, where the brakes take under 1 % of the engine energy (the loader and the
      // tractor stop on their own loads), at most 0.2 % of the engine energy; the speed error
      // where no limit holds; the path within 1 % of the trace's where the machine is limited
      // for under 5 % of the time.
      const double brakes = t["losses"]["brakes"].get<double>(), bd = t["E_brake_driving_J"].get<double>();
      const double E_engine = t["E_engine_J"].get<double>();
      if (brakes > 0.01 * E_engine) CHECK(bd <= 0.01 * brakes);
      else CHECK(bd <= 0.002 * E_engine);
      CHECK(t["speed_error_rms_following_kmh"].get<double>() <= 0.5);
      double limited = 0;
      for (const auto& [k, v] : t["limited"].items())
        if (k != "lagging") limited = std::max(limited, v.get<double>());
      const double path = t["distance_m"].get<double>(), trace_path = t["trace_distance_m"].get<double>();
      // (Where the machine is at a limit for longer — the buses at their pressure cut-off — the
      // path it loses is bounded against the quasi-static run's, which catches up as fast as the
      // machine can: the test of --method quasi_static.)
      if (limited < 0.05) CHECK(std::abs(path / trace_path - 1) <= 0.01);
      else CHECK(std::abs(path / trace_path - 1) <= 0.07);
      CHECK(t["rollback_m"].get<double>() <= 0.05);  // every shipped trace's brakes hold its machine
    }
    // Fuel: with a map, grams, litres per 100 km and a mean BSFC a diesel has; without, null
    // and the status saying so.
    REQUIRE(t.contains("fuel_status"));
    if (read(fs::path(HMT_SOURCE_DIR) / "problems" / (name_s + ".toml")).find("\nfuel_map = ") != std::string::npos) {
      CHECK(t["fuel_status"] != "no_map");
      CHECK(t["fuel_g"].get<double>() > 0);
      CHECK(t["bsfc_mean_g_kWh"].get<double>() > 190);
      CHECK(t["bsfc_mean_g_kWh"].get<double>() < 400);
      CHECK(t["fuel_L_per_100km"].get<double>() > 0);
      CHECK(t["fuel_outside_map_share"].get<double>() < 0.01);
      CHECK(j["engine_control"]["fuel_map"]["above_full_load"] == 377);
    } else {
      CHECK(t["fuel_status"] == "no_map");
      CHECK(t["fuel_g"].is_null());
    }
    const std::string csv = read(out / (std::string(name) + ".csv"));
    CHECK(csv.substr(0, csv.find('\n')).find("v_kmh") != std::string::npos);
    CHECK(csv.find("nan") == std::string::npos);
    CHECK(j["series"]["rows"].size() > 10);
  }
}

TEST_CASE("hmt simulate --strategy operating_line burns less than set_speed on every shipped bus trace", "[cli][simulate][fuel]") {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(HMT_SOURCE_DIR) / "problems"))
    if (e.path().extension() == ".toml" && read(e.path()).find("\nfuel_map = ") != std::string::npos &&
        read(e.path()).find("\ntrace = ") != std::string::npos)
      names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  REQUIRE(names.size() >= 6);
  for (const std::string& name : names) {
    if (kSanitized && name != "sort1_bus" && name != "hill_start_bus") continue;  // CI time: the same paths
    INFO(name);
    std::map<std::string, nlohmann::json> j;
    for (const char* s : {"set_speed", "operating_line"}) {
      const fs::path out = temp_dir() / ("strategy_" + std::string(s));
      const Run r = hmt("simulate " + std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml --strategy " + s +
                        " --format json --no-plot --quiet --out-dir " + out.string());
      INFO(r.out);
      REQUIRE(r.code == 0);
      j[s] = nlohmann::json::parse(read(out / (name + ".json")));
    }
    const auto& a = j["set_speed"]["totals"];
    const auto& b = j["operating_line"]["totals"];
    INFO("fuel " << a["fuel_g"] << " g at the set speed, " << b["fuel_g"] << " g on the operating line");
    CHECK(b["fuel_g"].get<double>() < a["fuel_g"].get<double>());
    CHECK(b["bsfc_mean_g_kWh"].get<double>() < a["bsfc_mean_g_kWh"].get<double>());
    // Both follow the trace: the driver's aims hold on the operating line too.
    CHECK(b["speed_error_rms_following_kmh"].get<double>() <= 0.5);
    CHECK(std::abs(b["distance_m"].get<double>() / b["trace_distance_m"].get<double>() - 1) <= 0.05);  // (the buses lose path at their pressure cut-off)
    CHECK(std::abs(b["energy_balance_error"].get<double>()) < 1e-4);
    const auto& line = j["operating_line"]["engine_control"]["operating_line"];
    REQUIRE(line["power_kW"].size() > 100);
    CHECK(line["speed_rpm"].size() == line["power_kW"].size());
    CHECK(j["operating_line"]["engine_control"]["strategy"] == "operating_line");
    CHECK(j["set_speed"]["engine_control"]["strategy"] == "set_speed");
  }
  {
    // The operating line needs a fuel map: one line naming the reason.
    const Run r = hmt("simulate " + std::string(HMT_SOURCE_DIR) + "/problems/wheel_loader_short_loading.toml --strategy operating_line "
                      "--no-plot --quiet --out-dir " + (temp_dir() / "strategy_nomap").string());
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(r.out.find("fuel map") != std::string::npos);
    CHECK(std::count(r.out.begin(), r.out.end(), '\n') <= 1);
  }
}

TEST_CASE("hmt simulate: each class of bad input exits with code 2 and names file, key and value", "[cli][simulate][errors]") {
  {
    const fs::path f = write("sim_valid.toml", kCycle);
    const Run r = hmt("simulate " + f.string() + " --no-plot --quiet --out-dir " + (temp_dir() / "sim_valid").string());
    INFO(r.out);
    CHECK(r.code == 0);
  }
  const std::vector<Bad> cases = {
      {"schedule times not increasing", variant_cycle("[[0.0, 0.3], [2.0, 0.6]]", "[[0.0, 0.3], [2.0, 0.6], [1.0, 0.5]]"),
       {"cycle.eps_1", "element 3", "does not follow"}},
      {"duplicate schedule time", variant_cycle("[[0.0, 0.3], [2.0, 0.6]]", "[[0.0, 0.3], [2.0, 0.6], [2.0, 0.5]]"),
       {"cycle.eps_1", "does not follow"}},
      {"setting outside [-1, 1]", variant_cycle("[[0.0, 0.3], [2.0, 0.6]]", "[[0.0, 0.3], [2.0, 1.5]]"),
       {"cycle.eps_1", "outside [-1, 1]"}},
      {"NaN setting", variant_cycle("[[0.0, 0.3], [2.0, 0.6]]", "nan"), {"cycle.eps_1 = nan", "finite"}},
      {"negative step", variant_cycle("step_s = 0.01", "step_s = -0.01"), {"simulation.step_s = -0.01", "positive"}},
      {"infinite step", variant_cycle("step_s = 0.01", "step_s = inf"), {"simulation.step_s", "finite"}},
      {"output interval not a whole number of steps", variant_cycle("step_s = 0.01", "step_s = 0.01\noutput_interval_s = 0.015"),
       {"simulation.output_interval_s", "whole number of steps"}},
      {"no line volume", variant_cycle("line_volume_L = 1.0", ""), {"hydraulics.line_volume_L", "missing"}},
      {"negative mass", variant_cycle("mass_kg = 8000.0", "mass_kg = -8000.0"), {"vehicle.mass_kg = -8000", "positive"}},
      {"unknown key", variant_cycle("rolling_resistance = 0.02", "rolling_resistance = 0.02\nrolling = 1"), {"vehicle.rolling", "unknown key"}},
      {"peak torque above peak power speed", variant_cycle("max_torque_rpm = 1400.0", "max_torque_rpm = 2400.0"),
       {"engine.max_torque_rpm = 2400", "below max_power_rpm"}},
      {"steady engine key", variant_cycle("speed_rpm = 2000.0", "speed_rpm = 2000.0\npower_kW = 100"), {"engine.power_kW", "full-load"}},
      {"missing trace", variant_cycle("load_kN = 3.0\neps_1 = [[0.0, 0.3], [2.0, 0.6]]", "trace = \"no_such_trace.csv\""),
       {"cycle.trace = \"no_such_trace.csv\""}},
      {"pressure cut-off at the relief setting", variant_cycle("line_volume_L = 1.0", "line_volume_L = 1.0\nrelief_bar = 400\npressure_cutoff_bar = 400"),
       {"hydraulics.pressure_cutoff_bar = 400", "below relief_bar"}},
      {"cut-off band as wide as the cut-off", variant_cycle("line_volume_L = 1.0", "line_volume_L = 1.0\nrelief_bar = 400\npressure_cutoff_bar = 380\npressure_cutoff_band_bar = 380"),
       {"hydraulics.pressure_cutoff_band_bar = 380", "below pressure_cutoff_bar"}},
      {"cut-off band without a cut-off", variant_cycle("line_volume_L = 1.0", "line_volume_L = 1.0\npressure_cutoff_band_bar = 20"),
       {"hydraulics.pressure_cutoff_band_bar = 20", "needs pressure_cutoff_bar"}},
      {"NaN cut-off", variant_cycle("line_volume_L = 1.0", "line_volume_L = 1.0\nrelief_bar = 400\npressure_cutoff_bar = nan"),
       {"hydraulics.pressure_cutoff_bar = nan"}},
  };
  check_bad_files("simulate", "sim_bad", cases);
  {
    // The driver's gains and limits have their physical ranges (a fuzz regression's gains of
    // 1e300 had run into an integrator failure).
    std::string loader = read(fs::path(HMT_SOURCE_DIR) / "problems" / "wheel_loader_short_loading.toml");
    loader = std::regex_replace(loader, std::regex("trace = \"cycles/"), "trace = \"" + std::string(HMT_SOURCE_DIR) + "/problems/cycles/");
    for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
             {"k_p_per_kmh", "1000"}, {"k_i_per_km", "-1"}, {"hold_speed_kmh", "0"}, {"preview_s", "11"},
             {"engine_overspeed_pct", "nan"}}) {
      const fs::path f = write("sim_driver_" + key + ".toml",
                               std::regex_replace(loader, std::regex("\\[cycle\\.driver\\]"), "[cycle.driver]\n" + key + " = " + value));
      const Run r = hmt("simulate " + f.string() + " --no-plot --quiet --out-dir " + (temp_dir() / "sim_driver").string());
      INFO(r.out);
      CHECK(r.code == 2);
      CHECK(r.out.find("cycle.driver." + key + " = " + value) != std::string::npos);
      CHECK(std::count(r.out.begin(), r.out.end(), '\n') <= 1);
    }
  }
  {
    // A time series beyond the memory: refused before the run, naming the key.
    const fs::path f = write("sim_long.toml", variant_cycle("t_end_s = 5.0", "t_end_s = 1e9"));
    const Run r = hmt_env("HMT_MEMORY_LIMIT_MB=64", "simulate " + f.string() + " --no-plot --out-dir " + (temp_dir() / "sim_long").string());
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(r.out.find("simulation.output_interval_s = 0.1") != std::string::npos);
    CHECK(r.out.find("needs") != std::string::npos);
  }
}

TEST_CASE("hmt simulate: a malformed or unreachable trace names the trace file, line and column", "[cli][simulate][errors]") {
  struct TraceCase {
    const char* what;
    std::string csv;
    std::vector<std::string> message;
  };
  const std::vector<TraceCase> cases = {
      {"not a number", "# test\nt_s,v_kmh\n0,0\n1,abc\n", {":4:", "v_kmh = 'abc'"}},
      {"NaN speed", "t_s,v_kmh\n0,0\n1,nan\n", {":3:", "v_kmh = 'nan'"}},
      {"times not increasing", "t_s,v_kmh\n0,0\n2,5\n1,6\n", {":4:", "t_s = 1", "does not follow"}},
      {"duplicate time", "t_s,v_kmh\n0,0\n2,5\n2,6\n", {":4:", "t_s = 2"}},
      {"reversing without reverse = true", "t_s,v_kmh\n0,0\n1,-5\n", {"reverses", "-5.0", "reverse = true"}},
      {"speed out of range", "t_s,v_kmh\n0,0\n1,-500\n", {":3:", "v_kmh = -500"}},
      {"missing column", "t_s,speed\n0,0\n", {":1:", "speed"}},
      {"ragged row", "t_s,v_kmh\n0,0\n1\n", {":3:", "1 cells"}},
      {"unreachable", "t_s,v_kmh\n0,0\n10,90\n20,0\n", {"reaches 90.0 km/h", "top speed"}},
      {"load beyond its range", "t_s,v_kmh,F_kN\n0,0,0\n1,1,1e300\n", {":3:", "F_kN = 1e+300", "physical range"}},
      {"time beyond its range", "t_s,v_kmh\n0,0\n1e12,1\n", {":3:", "t_s = 1000000000000", "physical range"}},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const TraceCase& c = cases[i];
    INFO(c.what);
    const std::string trace = "sim_trace_" + std::to_string(i) + ".csv";
    const fs::path t = write(trace, c.csv);
    const fs::path f = write("sim_trace_" + std::to_string(i) + ".toml",
                             variant_cycle("load_kN = 3.0\neps_1 = [[0.0, 0.3], [2.0, 0.6]]", "trace = \"" + trace + "\""));
    const Run r = hmt("simulate " + f.string() + " --no-plot --out-dir " + (temp_dir() / "sim_trace_out").string());
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(std::count(r.out.begin(), r.out.end(), '\n') == 1);
    CHECK(r.out.find(t.string()) != std::string::npos);
    for (const auto& m : c.message) CHECK(r.out.find(m) != std::string::npos);
  }
}

TEST_CASE("hmt study power-range: rows with the contract fields, the thesis's columns, physics of the rise", "[cli][study]") {
  const fs::path out = temp_dir() / "study_pr";
  const Run r = hmt(std::string("study power-range ") + HMT_SOURCE_DIR + "/problems/thesis_power_range.toml --format json --out-dir " +
                    out.string());
  INFO(r.out.substr(0, 2000));
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(read(out / "thesis_power_range.json"));
  const nlohmann::json& rows = j["rows"];
  REQUIRE(rows.size() == 19);  // 30 … 120 kW in steps of 5
  double last = 0;
  for (const auto& row : rows) {
    for (const char* f : {"power_kW", "torque_Nm", "efficiency", "thesis_efficiency", "transmission_efficiency"}) {
      INFO(f);
      REQUIRE(row.contains(f));
    }
    const double P = row["power_kW"], T = row["torque_Nm"], eta = row["efficiency"], eta_t = row["transmission_efficiency"];
    CHECK(std::abs(T - P * 1e3 / (1600 * 2 * M_PI / 60)) < 1e-9 * T);  // T = P/ω at 1600 rpm
    CHECK(eta > 0);
    CHECK(eta < 1);  // a fraction
    // The accessories (eq 93) are counted against the engine: η = η_trans·(1 − P_acc/P).
    CHECK(std::abs(eta - eta_t * (1 - row["accessory_kW"].get<double>() / P)) < 1e-12);
    // Constant-efficiency units: every loss scales with the power, η_trans is one number.
    CHECK(std::abs(eta_t - rows[0]["transmission_efficiency"].get<double>()) < 1e-9);
    CHECK(eta > last);  // rises with power, as the thesis's table: the accessories' share falls
    last = eta;
  }
  CHECK(rows[0]["thesis_efficiency"].get<double>() == Approx(0.8322));
  // Bad input: a power that is not positive names the key.
  const std::string text = read(fs::path(HMT_SOURCE_DIR) / "problems" / "thesis_power_range.toml");
  std::string bad = text;
  bad.replace(bad.find("power_kW_from = 30.0"), 20, "power_kW_from = -3.0");
  const fs::path f = write("study_bad.toml", bad);
  const Run e = hmt("study power-range " + f.string() + " --out-dir " + out.string());
  CHECK(e.code == 2);
  CHECK(e.out.find("study.power_kW_from") != std::string::npos);
  CHECK(std::count(e.out.begin(), e.out.end(), '\n') == 1);
}

TEST_CASE("hmt study working-cycle: the phases of the thesis cycle with their efficiency", "[cli][study]") {
  const fs::path out = temp_dir() / "study_wc";
  const Run r = hmt(std::string("study working-cycle ") + HMT_SOURCE_DIR + "/problems/thesis_working_cycle.toml --format json --out-dir " +
                    out.string());
  INFO(r.out.substr(0, 2000));
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(read(out / "thesis_working_cycle.json"));
  const nlohmann::json& ph = j["phases"];
  REQUIRE(ph.size() == 5);  // the segments of ε_1 = 0.75, 0.75 → 1, 1, 1 → 0.7, 0.7
  CHECK(ph[1]["phase"] == "accelerate");
  CHECK(ph[2]["phase"] == "uniform");
  CHECK(ph[3]["phase"] == "decelerate");
  for (const auto& p : ph) {
    CHECK(p["efficiency"].get<double>() > 0.5);
    CHECK(p["efficiency"].get<double>() < 1.0);
    CHECK(p["efficiency_min"].get<double>() <= p["efficiency"].get<double>() + 1e-9);
    CHECK(p["thesis_efficiency_min"].get<double>() == 0.9);
  }
  // More of the power on the mechanical path at ε_1 = 1 than at 0.75: higher efficiency (§6.8's reasoning).
  CHECK(ph[2]["efficiency"].get<double>() > ph[0]["efficiency"].get<double>());
  CHECK(ph[2]["hydrostatic_share"].get<double>() < ph[0]["hydrostatic_share"].get<double>());
  CHECK(std::abs(j["totals"]["energy_balance_error"].get<double>()) < 1e-4);
}

TEST_CASE("hmt ranges --format json: ranges and shifts with the contract fields; bad topology exits 2", "[cli][topology]") {
  const fs::path out = temp_dir() / "ranges";
  const Run r = hmt(std::string("ranges ") + HMT_SOURCE_DIR + "/problems/tractor_two_range_topology.toml --format json --out-dir " +
                    out.string());
  INFO(r.out.substr(0, 2000));
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(read(out / "tractor_two_range_topology.json"));
  REQUIRE(j["ranges"].size() == 2);
  for (const auto& g : j["ranges"])
    for (const char* f : {"name", "engaged", "ratio_min", "ratio_max", "full_mechanical_ratios"}) CHECK(g.contains(f));
  REQUIRE(j["shifts"].size() == 1);
  for (const char* f : {"from", "to", "ratio", "synchronous", "eps_1", "eps_2"}) CHECK(j["shifts"][0].contains(f));
  CHECK(read(out / "tractor_two_range_topology_control.csv").find("range,sigma,eps_1,eps_2,ratio,v_kmh") == 0);
  std::string bad = read(fs::path(HMT_SOURCE_DIR) / "problems" / "tractor_two_range_topology.toml");
  bad.replace(bad.find("engaged = [\"KH\"]"), 16, "engaged = []");
  const Run e = hmt("ranges " + write("ranges_bad.toml", bad).string() + " --out-dir " + out.string());
  CHECK(e.code == 2);
  CHECK(e.out.find("range 'road'") != std::string::npos);
  CHECK(std::count(e.out.begin(), e.out.end(), '\n') == 1);
}

TEST_CASE("hmt steady on a [topology]: ranges by schedule and by best efficiency, power balance at every point", "[cli][topology]") {
  const fs::path out = temp_dir() / "topo_steady";
  const std::string src = read(fs::path(HMT_SOURCE_DIR) / "problems" / "mathworks_cvt_4range_topology.toml");
  std::string best = src;
  best.replace(best.find("range_choice = \"schedule\""), 25, "range_choice = \"best_efficiency\"");
  std::map<std::string, nlohmann::json> runs;
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"sched", src}, {"best", best}}) {
    const Run r = hmt("steady " + write("topo_" + name + ".toml", text).string() + " --format json --no-plot --out-dir " + out.string());
    INFO(r.out.substr(0, 3000));
    REQUIRE(r.code == 0);
    runs[name] = nlohmann::json::parse(read(out / ("topo_" + name + ".json")));
    CHECK(read(out / ("topo_" + name + ".csv")).find(",range\n") != std::string::npos);
  }
  const auto& s = runs["sched"]["points"];
  const auto& b = runs["best"]["points"];
  REQUIRE(s.size() == 60);
  REQUIRE(b.size() == 60);
  CHECK(runs["sched"]["circuit"] == "topology");
  int last = 0, ok = 0, better = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i]["status"] != "ok") continue;
    ++ok;
    const double P_in = s[i]["P_in"], P_out = s[i]["P_out"], P_loss = s[i]["P_loss"];
    CHECK(std::abs(P_in - P_out - P_loss) <= 1e-9 * std::abs(P_in));
    // The schedule goes up through the ranges in shift order as the speed rises.
    const int r = std::stoi(s[i]["range"].get<std::string>());
    CHECK(r >= last);
    last = r;
    if (b[i]["status"] == "ok") {
      CHECK(b[i]["eta"].get<double>() >= s[i]["eta"].get<double>() - 1e-12);
      better += b[i]["eta"].get<double>() > s[i]["eta"].get<double>() + 1e-6;
    }
  }
  CHECK(ok >= 55);
  CHECK(last == 4);
  CHECK(better > 0);  // where ranges overlap, another range is sometimes more efficient
  // A file that asks for synchronous shifts and has one that is not exits 2 naming it: with a
  // 5:1 motor gear the shift points fall outside the pump's travel.
  std::string bad = src;
  bad.replace(bad.find("ratio = 1.4614"), 14, "ratio = 5.0");
  bad.replace(bad.find("range = ["), 9, "shifts = \"synchronous\"\nrange = [");
  const Run e = hmt("ranges " + write("topo_unsync.toml", bad).string() + " --out-dir " + out.string());
  CHECK(e.code == 2);
  CHECK(e.out.find("shift 1 → 2 (clutch K2) is not synchronous") != std::string::npos);
  CHECK(std::count(e.out.begin(), e.out.end(), '\n') == 1);
  // A [topology] with a schedule sweep is refused, naming the key.
  std::string sched = src;
  sched.replace(sched.find("mode = \"speed\""), 14, "mode = \"schedule\"");
  const Run m = hmt("steady " + write("topo_mode.toml", sched).string() + " --out-dir " + out.string());
  CHECK(m.code == 2);
  CHECK(m.out.find("mode") != std::string::npos);
}

TEST_CASE("hmt optimise never reports a worse design than its feasible start with either solver", "[cli][topology][design]") {
  // The two-range tractor from NLopt's optimum: on its kinks (the range chosen by best
  // efficiency, ε_2 at its bound) Ipopt alone moved uphill from there to a worse design and
  // called it a success.
  const fs::path out = temp_dir() / "incumbent";
  const std::string dir = std::string(HMT_SOURCE_DIR) + "/problems/";
  const Run first = hmt("optimise " + dir + "tractor_two_range_design.toml --solver nlopt --format json --no-plot --quiet --out-dir " + out.string());
  REQUIRE(first.code == 0);
  const nlohmann::json a = nlohmann::json::parse(read(out / "tractor_two_range_design_optimum.json"));
  REQUIRE(a["status"] == "success");
  // The same file, started at that optimum.
  std::string text = read(fs::path(dir) / "tractor_two_range_design.toml");
  for (const auto& [name, value] : a["design"].items()) {
    const std::string key = "{ name = \"" + name + "\",";
    const std::size_t at = text.find(key);
    REQUIRE(at != std::string::npos);
    const std::size_t close = text.find(" }", at);
    std::ostringstream start;
    start << std::setprecision(17) << ", start = " << value.get<double>();
    text.insert(close, start.str());
  }
  const fs::path f = write("tractor_two_range_from_optimum.toml", text);
  for (const char* solver : {"ipopt", "nlopt"}) {
    INFO(solver);
    const Run r = hmt("optimise " + f.string() + " --solver " + solver + " --format json --no-plot --quiet --out-dir " + out.string());
    INFO(r.out.substr(0, 2000));
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / "tractor_two_range_from_optimum_optimum.json"));
    CHECK(j["start_objective"].get<double>() == Approx(a["objective"].get<double>()).epsilon(1e-9));
    CHECK(j["objective"].get<double>() <= j["start_objective"].get<double>() * (1 + 1e-9));
    CHECK(j["status"] == "success");
  }
}

TEST_CASE("hmt optimise on layouts: shift targets with tooth counts, and the two-range tractor that meets 55 kN and 50 km/h", "[cli][topology][design]") {
  const fs::path out = temp_dir() / "layout_opt";
  const std::string dir = std::string(HMT_SOURCE_DIR) + "/problems/";
  // Sanitizer builds: the search itself runs in test_layout_design.cpp; here the two smaller runs.
  if (!kSanitized) {
    const Run r = hmt("optimise " + dir + "tractor_four_range_design.toml --format json --no-plot --quiet --threads 2 --out-dir " + out.string());
    INFO(r.out.substr(0, 3000));
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / "tractor_four_range_design_optimum.json"));
    CHECK(j["status"] == "success");
    CHECK(j["kind"] == "layout");
    CHECK(j["search"]["combinations"].get<int>() > 1000);
    CHECK(j["search"]["guarantee"].get<std::string>().find("exhaustive") == 0);
    // Every target met to a few per cent, every shift inside the pump's travel.
    for (const auto& p : j["points"]) {
      CHECK(std::abs(p["v_kmh"].get<double>() - p["target_kmh"].get<double>()) < 1.0);
      CHECK(std::abs(p["eps_1"].get<double>() - p["target_eps_1"].get<double>()) < 0.02);
    }
    for (const auto& c : j["constraints"]) CHECK(c["g"].get<double>() <= 1e-6);
    // Odd and multiple of 3: the sun teeth assemble with 99-tooth rings and 3 planets.
    for (const char* k : {"planetary.PG1.z_sun", "planetary.PG2.z_sun", "planetary.PG3.z_sun"}) {
      const int z = int(j["design"][k].get<double>());
      CHECK(z % 3 == 0);
      CHECK((99 - z) % 2 == 0);
    }
  }
  {
    const Run r = hmt("optimise " + dir + "tractor_two_range_design.toml --format json --no-plot --quiet --out-dir " + out.string());
    INFO(r.out.substr(0, 3000));
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / "tractor_two_range_design_optimum.json"));
    CHECK(j["status"] == "success");
    CHECK(j["objective"].get<double>() < j["start_objective"].get<double>());
    bool force = false, top = false;
    for (const auto& p : j["points"]) {
      CHECK(p["status"] == "ok");
      CHECK(std::abs(p["dp_bar"].get<double>()) <= 450.0 + 1e-6);
      force = force || (p["label"] == "max force" && p["F_kN"].get<double>() == 55.0 && p["range"] == "field");
      top = top || (p["label"] == "top speed" && p["v_kmh"].get<double>() == 50.0 && p["range"] == "road");
    }
    CHECK(force);
    CHECK(top);
    for (const auto& c : j["constraints"]) CHECK(c["g"].get<double>() <= 1e-6);
  }
  {
    // The loader found by wheel_loader_four_range_design.toml: 115 kN at 1.5 km/h inside the
    // pressure limit, and 38 km/h in range 4.
    std::string src = read(fs::path(dir) / "wheel_loader_four_range_topology.toml");
    src.replace(src.find("load = \"engine\""), 15, "load = \"tractive_force\"\ntractive_force_kN = 115.0");
    src.replace(src.find("v_kmh_end = 38.0"), 16, "v_kmh_end = 1.5");
    src.replace(src.find("points = 75"), 11, "points = 3");
    const Run r = hmt("steady " + write("loader115.toml", src).string() + " --format json --no-plot --quiet --out-dir " + out.string());
    REQUIRE(r.code == 0);
    const nlohmann::json j = nlohmann::json::parse(read(out / "loader115.json"));
    const auto& last = j["points"].back();
    CHECK(last["status"] == "ok");
    CHECK(std::abs(last["v_kmh"].get<double>() - 1.5) < 1e-9);
    CHECK(std::abs(last["F_t"].get<double>() - 115e3) < 1.0);
    const Run q = hmt("ranges " + dir + "wheel_loader_four_range_topology.toml --format json --no-plot --quiet --out-dir " + out.string());
    REQUIRE(q.code == 0);
    const nlohmann::json k = nlohmann::json::parse(read(out / "wheel_loader_four_range_topology.json"));
    CHECK(k["ranges"][3]["v_max_kmh"].get<double>() >= 38.0);
    for (const auto& s : k["shifts"]) CHECK(s["synchronous"].get<bool>());
  }
}

TEST_CASE("hmt ranges: the control table marks where the schedule uses each range, with every member's speed", "[cli][topology]") {
  const fs::path out = temp_dir() / "ranges_used";
  const Run r = hmt(std::string("ranges ") + HMT_SOURCE_DIR + "/problems/mathworks_cvt_4range_topology.toml --format json --no-plot --quiet --out-dir " +
                    out.string());
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(read(out / "mathworks_cvt_4range_topology.json"));
  std::istringstream csv(read(out / "mathworks_cvt_4range_topology_control.csv"));
  std::string line;
  std::getline(csv, line);
  CHECK(line.find(",used,e_rpm,p_rpm,m_rpm,s1_rpm") != std::string::npos);
  std::map<std::string, std::pair<double, double>> used;  // per range: lowest and highest used speed ratio
  while (std::getline(csv, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) c.push_back(x);
    REQUIRE(c.size() == 9 + 10);
    CHECK(std::abs(std::stod(c[9]) - 2200.0) < 1e-6);  // the engine's speed
    if (c[8] != "1") continue;
    auto& u = used.emplace(c[0], std::pair<double, double>{1e9, -1e9}).first->second;
    u.first = std::min(u.first, std::stod(c[4]));
    u.second = std::max(u.second, std::stod(c[4]));
  }
  REQUIRE(used.size() == 4);
  // Each range is used from the shift into it to the shift out of it (to the sampling).
  for (std::size_t s = 0; s < 3; ++s) {
    const double R = j["shifts"][s]["ratio"].get<double>();
    const std::string from = j["shifts"][s]["from"], to = j["shifts"][s]["to"];
    CHECK(used[from].second <= R + 1e-9);
    CHECK(used[from].second > R - 0.01);
    CHECK(used[to].first >= R - 1e-9);
    CHECK(used[to].first < R + 0.01);
  }
}

TEST_CASE("hmt sweep: the contract's columns, the same file on 1 and 2 threads, a killed sweep resumed gives the same file", "[cli][sweep]") {
  const std::string problem = std::string(HMT_SOURCE_DIR) + "/problems/thesis_output_coupled_design.toml";
  const fs::path a = temp_dir() / "sweep1", b = temp_dir() / "sweep2";
  const std::string csv = "thesis_output_coupled_design_sweep.csv";
  for (const char* method : {"sobol", "lhs", "grid"}) {
    INFO(method);
    const Run r1 = hmt("sweep " + problem + " --method " + method + " --points 40 --seed 3 --threads 1 --quiet --no-plot --out-dir " + a.string());
    const Run r2 = hmt("sweep " + problem + " --method " + method + " --points 40 --seed 3 --threads 2 --quiet --no-plot --out-dir " + b.string());
    REQUIRE(r1.code == 0);
    REQUIRE(r2.code == 0);
    const std::string full = read(a / csv);
    CHECK(full == read(b / csv));
    // The header: every free variable in the file's units, objective, feasible, a column per constraint.
    const std::string header = full.substr(0, full.find('\n'));
    CHECK(header.find("index,lockup_ratio,k_hm,pump_displacement_cm3,motor_displacement_cm3,objective,feasible,max_violation,dp[0") == 0);
    const long rows = long(std::count(full.begin(), full.end(), '\n')) - 1;
    CHECK(rows == (std::string(method) == "grid" ? 16 : 40));  // a grid of 2^4 (40 rounds down to k^4)
    // Kill it: keep the header, the first rows and half a row; --resume must give the same file.
    std::size_t cut = 0;
    for (int k = 0; k < 12; ++k) cut = full.find('\n', cut) + 1;
    cut += 17;
    {
      std::ofstream f(b / csv, std::ios::trunc);
      f << full.substr(0, cut);
    }
    const Run r3 = hmt("sweep " + problem + " --method " + method + " --points 40 --seed 3 --threads 2 --quiet --no-plot --resume --out-dir " + b.string());
    REQUIRE(r3.code == 0);
    CHECK(read(b / csv) == full);
  }
  // Resume refuses another sweep's file; a sweep needs continuous variables.
  const Run bad = hmt("sweep " + problem + " --method sobol --points 41 --seed 3 --quiet --no-plot --resume --out-dir " + b.string());
  CHECK(bad.code == 2);
  CHECK(bad.out.find("written by another sweep") != std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(read(a / "thesis_output_coupled_design_sweep.json"));
  CHECK(j["designs"] == 16);
  CHECK(j["complete"] == true);
}

// mpirun as root needs --allow-run-as-root; two ranks on a machine of two cores may need
// --oversubscribe (threads count as slots in some OpenMPI settings).
namespace {
// Why the MPI runs cannot be tested here ("" when they can).
std::string mpi_skip_reason() {
  if (kSanitized) return "OpenMPI's own allocations are not ours to sanitize: the MPI runs are in the Release suite";
  if (hmt("--version").out.find("MPI: no") != std::string::npos) return "hmt was built without MPI";
  if (std::system("command -v mpirun >/dev/null 2>&1") != 0) return "mpirun is not installed (scripts/install-deps.sh brings openmpi-bin)";
  return "";
}
const std::string kMpirun2 = "OMPI_MCA_rmaps_base_oversubscribe=1 mpirun -n 2 --allow-run-as-root --oversubscribe";
}  // namespace

TEST_CASE("hmt sweep over 2 MPI ranks gives the same file as one process, and resumes", "[cli][sweep][mpi]") {
  if (const std::string why = mpi_skip_reason(); !why.empty()) {
    WARN("skipped: " << why);
    return;
  }
  const std::string& mpirun = kMpirun2;
  struct Case {
    const char* problem;
    const char* stem;
    int points;
  };
  for (const Case& c : {Case{"thesis_output_coupled_design", "thesis_output_coupled_design", 700},
                        Case{"wheel_loader_cycle_design", "wheel_loader_cycle_design", 21}}) {
    INFO(c.problem);
    const std::string problem = std::string(HMT_SOURCE_DIR) + "/problems/" + c.problem + ".toml";
    const fs::path one = temp_dir() / (std::string("mpi1_") + c.stem), two = temp_dir() / (std::string("mpi2_") + c.stem);
    const std::string args = " --method sobol --points " + std::to_string(c.points) + " --quiet --no-plot --out-dir ";
    const Run r1 = hmt("sweep " + problem + args + one.string() + " --threads 1");
    const Run r2 = hmt_env(mpirun, "sweep " + problem + args + two.string() + " --threads 1");
    REQUIRE(r1.code == 0);
    INFO(r2.out);
    REQUIRE(r2.code == 0);
    const std::string csv = std::string(c.stem) + "_sweep.csv";
    const std::string full = read(one / csv);
    CHECK(long(std::count(full.begin(), full.end(), '\n')) == c.points + 1);
    CHECK(read(two / csv) == full);
    CHECK(read(two / (std::string(c.stem) + "_sweep.json")) == read(one / (std::string(c.stem) + "_sweep.json")));
    // Killed after some rows: two ranks with two threads each resume it to the same file.
    std::size_t cut = 0;
    for (int k = 0; k < c.points / 3; ++k) cut = full.find('\n', cut) + 1;
    {
      std::ofstream f(two / csv, std::ios::trunc);
      f << full.substr(0, cut + 5);
    }
    const Run r3 = hmt_env(mpirun, "sweep " + problem + args + two.string() + " --threads 2 --resume");
    INFO(r3.out);
    REQUIRE(r3.code == 0);
    CHECK(read(two / csv) == full);
  }
  // Another command under mpirun runs once, on rank 0.
  const fs::path d = temp_dir() / "mpi_steady";
  const Run s = hmt_env(mpirun, "steady " + std::string(HMT_SOURCE_DIR) + "/problems/thesis_output_coupled.toml --no-plot --out-dir " + d.string());
  CHECK(s.code == 0);
  CHECK(s.out.find("runs on MPI rank 0 only (2 ranks started") != std::string::npos);
  CHECK(fs::exists(d / "thesis_output_coupled.csv"));
}

TEST_CASE("hmt optimise over 2 MPI ranks (starts, tooth pairs, Pareto points' starts, layout lattices) gives the result of one process", "[cli][optimise][mpi]") {
  if (const std::string why = mpi_skip_reason(); !why.empty()) {
    WARN("skipped: " << why);
    return;
  }
  struct Case {
    const char* problem;
    const char* args;
  };
  // Ipopt and the default NLopt strategy over 4 starts; the tooth search over its pairs (and
  // the relaxation's starts); a Pareto front; a cycle design; a layout search's lattice.
  for (const Case& c : {Case{"thesis_output_coupled_design", "--starts 4"}, Case{"thesis_input_coupled_design", "--starts 3 --solver nlopt"},
                        Case{"thesis_output_coupled_teeth_design", "--starts 2"}, Case{"tractor_output_coupled_design", "--starts 2"},
                        Case{"wheel_loader_cycle_design", "--starts 2"}, Case{"tractor_four_range_design", "--threads 1"}}) {
    INFO(c.problem << " " << c.args);
    const std::string problem = std::string(HMT_SOURCE_DIR) + "/problems/" + c.problem + ".toml";
    const fs::path one = temp_dir() / (std::string("mpi_opt1_") + c.problem), two = temp_dir() / (std::string("mpi_opt2_") + c.problem);
    const std::string args = std::string(" ") + c.args + " --quiet --no-plot --format json --out-dir ";
    const Run r1 = hmt("optimise " + problem + args + one.string());
    const Run r2 = hmt_env(kMpirun2, "optimise " + problem + args + two.string());
    REQUIRE(r1.code == 0);
    INFO(r2.out);
    REQUIRE(r2.code == 0);
    nlohmann::json a = nlohmann::json::parse(read(one / (std::string(c.problem) + "_optimum.json")));
    nlohmann::json b = nlohmann::json::parse(read(two / (std::string(c.problem) + "_optimum.json")));
    std::size_t printed = 0;  // rank 0 alone prints the record
    for (std::size_t at = r2.out.find("\"objective_kind\""); at != std::string::npos; at = r2.out.find("\"objective_kind\"", at + 1)) ++printed;
    CHECK(printed == 1);
    for (nlohmann::json* j : {&a, &b}) {
      j->erase("wall_s");
      j->erase("evaluator_s");
      if (j->contains("search")) (*j)["search"].erase("wall_s");  // a layout search's
    }
    CHECK(a == b);  // every start, pair, point and lattice point, bit for bit (parsed doubles round-trip)
    CHECK(!a["objective"].is_null());
  }
}

TEST_CASE("Keys beyond their physical range are refused in one line naming the key (the fuzz run's cases)", "[cli][errors]") {
  // Each had run into a NaN, an -inf in a file or a half-minute optimisation of an absurd machine.
  struct Case {
    const char* command;
    const char* file;
    std::string from, to, says;
  };
  const std::vector<Case> cases = {
      {"study power-range", "thesis_power_range.toml", "k_p = 1.0", "k_p = 1e308", "gears.k_p = 1e+308"},
      {"study power-range", "thesis_power_range.toml", "eta_hm = 0.88", "eta_hm = 1e-308", "pump.loss.eta_hm = 1e-308"},
      {"steady", "thesis_output_coupled.toml", "k_p = 1.0", "k_p = 1e308", "gears.k_p = 1e+308"},
      {"ranges", "tractor_two_range_topology.toml", "displacement_cm3 = 150.0", "displacement_cm3 = 1.79e308",
       "pump.displacement_cm3 = 1.79e+308"},
      {"optimise", "wheel_loader_cycle_design.toml", "max_power_kW = ", "max_power_kW = 1.5e8 #", "engine.max_power_kW = 150000000"},
      {"study power-range", "thesis_power_range.toml", "power_kW_from = 30.0", "power_kW_from = 1e9", "study.power_kW_from = 1000000000"},
      {"ranges", "tractor_two_range_topology.toml", "to = \"y1\", ratio = 0.8", "to = \"y1\", ratio = 1e300",
       "topology.gear[2].ratio = 1e+300"},
      {"ranges", "tractor_two_range_topology.toml", "to = \"y1\", ratio = 0.8, eta = 0.98", "to = \"y1\", ratio = 0.8, eta = 1e-300",
       "eta = 1e-300"},
  };
  for (const Case& c : cases) {
    INFO(c.command << " " << c.file << ": " << c.to);
    std::string text = read(fs::path(HMT_SOURCE_DIR) / "problems" / c.file);
    const std::size_t at = text.find(c.from);
    REQUIRE(at != std::string::npos);
    text.replace(at, c.from.size(), c.to);
    // Relative data files (traces, engine maps) resolve from the shipped folder.
    text = std::regex_replace(text, std::regex("\"(cycles|engines)/"), "\"" + std::string(HMT_SOURCE_DIR) + "/problems/$1/");
    const fs::path f = write(std::string("range_") + c.file, text);
    const Run r = hmt(std::string(c.command) + " " + f.string() + " --out-dir " + (temp_dir() / "range_out").string());
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(r.out.find(c.says) != std::string::npos);
    const bool says_range = r.out.find("physical range") != std::string::npos || r.out.find("at least 0.01") != std::string::npos;
    CHECK(says_range);
    CHECK(std::count(r.out.begin(), r.out.end(), '\n') <= 1);
  }
}

TEST_CASE("hmt simulate --method quasi_static: the dynamic run's schema, the audit closed, the dynamic totals matched", "[cli][simulate][quasi_static]") {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(HMT_SOURCE_DIR) / "problems"))
    if (e.path().extension() == ".toml" && read(e.path()).find("\ntrace = ") != std::string::npos)
      names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  REQUIRE(names.size() >= 8);
  // The quasi-static totals agree with the dynamic run's within the issue's bounds on every
  // shipped trace (E_engine and fuel 3 %, the transmission's losses 5 %), with both strategies
  // where the machine has a fuel map.
  for (const std::string& name : names) {
    if (kSanitized && name != "sort1_bus" && name != "wheel_loader_short_loading") continue;
    INFO(name);
    std::map<std::string, nlohmann::json> j;
    const bool map = read(fs::path(HMT_SOURCE_DIR) / "problems" / (name + ".toml")).find("\nfuel_map = ") != std::string::npos;
    for (const char* m : {"dynamic", "quasi_static"}) {
      for (const std::string strategy : {"set_speed", "operating_line"}) {
        if (strategy == "operating_line" && (!map || kSanitized)) continue;
        const fs::path out = temp_dir() / ("method_" + std::string(m) + "_" + strategy);
        const Run r = hmt("simulate " + std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml --method " + m +
                          " --strategy " + strategy + " --format json --no-plot --quiet --out-dir " + out.string());
        INFO(r.out);
        REQUIRE(r.code == 0);
        j[std::string(m) + (strategy == "set_speed" ? "" : "_" + strategy)] = nlohmann::json::parse(read(out / (name + ".json")));
      }
    }
    const auto& d = j["dynamic"]["totals"];
    const auto& q = j["quasi_static"]["totals"];
    CHECK(q["method"] == "quasi_static");
    // The same schema: every key of the dynamic totals (the estimate of the step error is null).
    for (const auto& [k, v] : d.items()) {
      INFO(k);
      CHECK(q.contains(k));
    }
    CHECK(q["step_error_estimate"].is_null());
    // The midpoint scheme closes the audit to the steady solves' tolerance; with a slipping
    // tyre to 1e-5 (the slip's rate of change is left out of the output's inertia power).
    const bool slip = read(fs::path(HMT_SOURCE_DIR) / "problems" / (name + ".toml")).find("tyre = \"slip\"") != std::string::npos;
    CHECK(std::abs(q["energy_balance_error"].get<double>()) < (slip ? 1e-5 : 1e-9));
    CHECK(q["E_engine_J"].get<double>() > 0);
    // No brakes against the drive, the path the trace's where the machine follows it.
    CHECK(q["E_brake_driving_J"].get<double>() <= 1e-6 * q["E_engine_J"].get<double>());
    CHECK(q["distance_m"].get<double>() <= q["trace_distance_m"].get<double>() * (1 + 1e-9));
    CHECK(q["distance_m"].get<double>() >= 0.95 * q["trace_distance_m"].get<double>());
    // The series has the dynamic run's columns.
    CHECK(j["quasi_static"]["series"]["columns"] == j["dynamic"]["series"]["columns"]);
    for (const std::string strategy : {"", "_operating_line"}) {
      if (!j.count("dynamic" + strategy)) continue;
      INFO("strategy" << (strategy.empty() ? " set_speed" : strategy));
      const auto& a = j["dynamic" + strategy]["totals"];
      const auto& b = j["quasi_static" + strategy]["totals"];
      const auto rel = [&](const char* k) { return std::abs(b[k].get<double>() / a[k].get<double>() - 1); };
      CHECK(rel("E_engine_J") <= 0.03);
      CHECK(rel("E_loss_transmission_J") <= 0.05);
      if (a["fuel_g"].is_number()) CHECK(rel("fuel_g") <= 0.03);
      // The quasi-static vehicle catches up as fast as the machine allows: the dynamic driver
      // loses no more than 1.5 % of the path beyond what the machine's limits cost it.
      CHECK(a["distance_m"].get<double>() >= (1 - 0.015) * b["distance_m"].get<double>());
    }
  }
  {
    // A cycle of schedules has no trace to work back: one line naming the reason.
    const Run r = hmt("simulate " + std::string(HMT_SOURCE_DIR) + "/problems/thesis_scenario_1.toml --method quasi_static --no-plot "
                      "--quiet --out-dir " + (temp_dir() / "method_schedule").string());
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(r.out.find("trace") != std::string::npos);
    CHECK(std::count(r.out.begin(), r.out.end(), '\n') <= 1);
  }
}

TEST_CASE("The bus fuel design: searched quasi-static on the operating line, verified on the dynamic model", "[cli][design][fuel]") {
  const Run r = hmt("optimise " + std::string(HMT_SOURCE_DIR) + "/problems/city_bus_fuel_design.toml --solver nlopt --format json "
                    "--quiet --no-plot --out-dir " + (temp_dir() / "fuel_design").string());
  INFO(r.out.substr(0, 600));
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK(j["status"] == "success");
  CHECK(j["objective_kind"] == "fuel_g");
  const auto& c = j["cycle"];
  CHECK(c["method"] == "quasi_static");
  const double qs_opt = c["optimum"]["objective: fuel [g]"].get<double>(), qs_base = c["baseline"]["objective: fuel [g]"].get<double>();
  const double dyn_opt = c["dynamic_check"]["optimum"]["objective: fuel [g]"].get<double>();
  const double dyn_base = c["dynamic_check"]["baseline"]["objective: fuel [g]"].get<double>();
  CHECK(qs_opt < qs_base);
  // The dynamic model confirms the search: the optimum burns less there too, feasibly, and the
  // two models' fuel agree within 3 % at both designs.
  CHECK(dyn_opt < dyn_base);
  CHECK(c["dynamic_check"]["optimum_feasible"] == true);
  CHECK(std::abs(qs_opt / dyn_opt - 1) <= 0.03);
  CHECK(std::abs(qs_base / dyn_base - 1) <= 0.03);
}

TEST_CASE("hmt simulate with a fuel map draws the engine map with its operating line", "[cli][simulate][fuel]") {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    WARN("gnuplot not found: the engine-map plot is not checked");
    return;
  }
  const fs::path out = temp_dir() / "engine_map";
  const Run r = hmt("simulate " + std::string(HMT_SOURCE_DIR) + "/problems/sort2_bus.toml --strategy operating_line --out-dir " +
                    out.string());
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(r.out.find("gnuplot failed") == std::string::npos);
  for (const char* png : {"sort2_bus_series.png", "sort2_bus_energy.png", "sort2_bus_engine_map.png"}) {
    INFO(png);
    REQUIRE(fs::exists(out / png));
    CHECK(fs::file_size(out / png) > 20000);
  }
  // The plotted line is the JSON's: the curves file holds the full-load curve, then the line.
  const std::string curves = read(out / "sort2_bus_engine_curves.dat");
  CHECK(curves.find("\n\n\n") != std::string::npos);
  CHECK(std::count(curves.begin(), curves.end(), '\n') > 300);
}
