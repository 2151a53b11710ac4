// phri backup: an online copy of a data folder's database (store/backup.h), safe while phri serve
// runs on that folder; prints one line saying what was copied and what else a restore needs.
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "store/backup.h"

namespace phri::cli {
namespace {

struct BackupArgs {
  std::string data = "data";
  std::string out;
};

int run_backup(const BackupArgs& a) {
  const std::string db = (std::filesystem::path(a.data) / "phri.db").string();
  Result<server::BackupReport> report = server::backup_database(db, a.out);
  if (!report.ok()) return exit_code_for(report.status());
  std::printf(
      "phri: backed up %s to %s (%lld pages, %lld bytes, %.2f s); to restore, put it in a new "
      "data folder as phri.db beside copies of %s/datasets and %s/jobs\n",
      db.c_str(), a.out.c_str(), static_cast<long long>(report->pages),
      static_cast<long long>(report->bytes), report->seconds, a.data.c_str(), a.data.c_str());
  return 0;
}

}  // namespace

void register_backup(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<BackupArgs>();
  CLI::App* cmd = app.add_subcommand(
      "backup",
      "Copy a data folder's database to a file with SQLite's online backup, while phri serve may "
      "be running on it (one consistent snapshot; the server's writes go on)");
  cmd->add_option("--data", args->data, "Data folder holding phri.db")->capture_default_str();
  cmd->add_option("--out", args->out, "File to write the copy to (replaced when it exists)")
      ->required();
  cmd->callback([args, exit_code] { *exit_code = run_backup(*args); });
}

}  // namespace phri::cli
