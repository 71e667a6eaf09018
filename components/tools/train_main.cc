/// skinwbc_train: train a model file from a CSV table, by command line.
///
///   skinwbc_train gp --csv data.csv --inputs q0,q1,q2,q3,fx,fy,fz
///                 --outputs t0,t1,t2,t3 --out expert0.gp [--restarts 3] [--seed 1]
///
/// Fits the exact GP of Calandra eqs. (8)-(10) (SE-ARD kernel,
/// hyperparameters by maximising the log marginal likelihood with L-BFGS
/// and restarts) and writes the versioned model file skinwbc_gp_expert
/// loads. Prints the log marginal likelihood per output. Bad input — a
/// missing column, a non-numeric field, a ragged row — fails with the file,
/// line and column, and exit code 2; nothing is written then.
#include <CLI/CLI.hpp>

#include <cstdio>

#include "components/gp/gp_model_file.h"
#include "components/gp/gp_regression.h"
#include "components/tools/csv_table.h"

using namespace skinwbc;

int main(int argc, char** argv) {
  CLI::App app("skinwbc model training");
  app.require_subcommand(1);
  auto* gp_cmd = app.add_subcommand("gp", "train a GP contact expert (or ID model) from a CSV table");
  std::string csv, inputs, outputs, out;
  int restarts = 3, max_iterations = 200;
  std::uint64_t seed = 1;
  gp_cmd->add_option("--csv", csv, "training table (header line, then numbers)")->required();
  gp_cmd->add_option("--inputs", inputs, "input columns, comma separated")->required();
  gp_cmd->add_option("--outputs", outputs, "output columns, comma separated")->required();
  gp_cmd->add_option("--out", out, "model file to write")->required();
  gp_cmd->add_option("--restarts", restarts, "random restarts of L-BFGS")->check(CLI::Range(0, 100));
  gp_cmd->add_option("--max-iterations", max_iterations, "L-BFGS iterations per start")
      ->check(CLI::Range(1, 100000));
  gp_cmd->add_option("--seed", seed, "seed of the restarts");
  CLI11_PARSE(app, argc, argv);

  try {
    const auto table = tools::read_csv(csv);
    const auto in_cols = tools::split_list(inputs);
    const auto out_cols = tools::split_list(outputs);
    const Eigen::MatrixXd X = table.select(in_cols);
    const Eigen::MatrixXd Y = table.select(out_cols);
    gp::TrainOptions opt;
    opt.restarts = restarts;
    opt.max_iterations = max_iterations;
    opt.seed = seed;
    gp::TrainReport report;
    const auto model = gp::GpModel::train(X, Y, opt, &report);
    gp::save_model(model, out);
    std::printf("skinwbc_train gp: %lld samples, %zu inputs, %zu outputs -> %s (%.2f s)\n",
                static_cast<long long>(X.rows()), in_cols.size(), out_cols.size(), out.c_str(),
                report.seconds);
    for (std::size_t p = 0; p < out_cols.size(); ++p) {
      std::printf("  %-12s log marginal likelihood %.4f, noise std %.4g\n", out_cols[p].c_str(),
                  report.outputs[p].log_marginal_likelihood, model.noise_std(static_cast<int>(p)));
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_train: %s\n", e.what());
    return 2;
  }
}
