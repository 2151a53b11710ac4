// Rows that more than one of the store's table files reads or writes: a job with its sweep's
// dataset and config and its test results, the metrics of an epoch or a test split, and a
// job's results and separability. For the store's files only (store/*.cc).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "phri/epoch_record.h"
#include "phri/status.h"
#include "store/records.h"
#include "store/sqlite.h"

namespace phri::server::sql {

// A job with its sweep's dataset, its config (the sweep's with the job's grid point over it), its
// name, notes, tags and grid point, its test results and its provenance (job_row's columns); a
// query adds its WHERE and ORDER BY.
extern const char* const kJobSelect;
Result<JobRecord> job_row(const Stmt& st);
// Every row a job query gives.
Result<std::vector<JobRecord>> job_rows(Stmt& st);

// The three pooled MSEs of a split (no open-loop curves).
SplitMetrics split_metrics(double obs, double action, double policy);
// The open-loop curves of a SplitMetrics as stored (migration 0006), and back. A NULL or
// unreadable column leaves them empty.
std::string open_loop_text(const SplitMetrics& m);
void read_open_loop(const Stmt& st, int column, SplitMetrics& m);

// Stores (replacing) one epoch's record.
Status insert_epoch(sqlite3* db, int64_t job_id, const EpochRecord& e);
// Drops a job's epochs, latents, test results, separability and provenance.
Status delete_results(sqlite3* db, int64_t job_id);
// Sets the name, notes and tags (those given) of row id of table (sweeps or jobs); NotFound
// naming field id ("no <noun> <id>") when there is no such row. The caller holds the write lock.
Status update_annotation(sqlite3* db, const char* table, const char* noun, int64_t id,
                         const std::optional<std::string>& name,
                         const std::optional<std::string>& notes,
                         const std::optional<std::vector<std::string>>& tags);
// Stores (replacing) a job's separability.
Status insert_separability(sqlite3* db, int64_t job_id, const LatentSeparability& s);

}  // namespace phri::server::sql
