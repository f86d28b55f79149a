// The `metacell` subcommands; each is a thin layer over the libraries.
#pragma once

#include <CLI/CLI.hpp>

namespace metacell::tools {

// Each adds its subcommand to `app`; the callback runs it and sets `exit_code`.
void add_demo(CLI::App& app, int& exit_code);
void add_ingest(CLI::App& app, int& exit_code);
void add_fields(CLI::App& app, int& exit_code);
void add_info(CLI::App& app, int& exit_code);
void add_verify(CLI::App& app, int& exit_code);
void add_stab(CLI::App& app, int& exit_code);
void add_compare(CLI::App& app, int& exit_code);

}  // namespace metacell::tools
