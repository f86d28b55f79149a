// metacell: demo, ingest, fields, info, verify, stab, compare. The MPI drivers are metacell-query and metacell-render.
#include <iostream>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"metacell — out-of-core isosurfaces and volume rendering of unstructured tetrahedral grids"};
  app.set_version_flag("--version", METACELL_VERSION);
  app.require_subcommand(1);
  int exit_code = 0;
  metacell::tools::add_demo(app, exit_code);
  metacell::tools::add_ingest(app, exit_code);
  metacell::tools::add_fields(app, exit_code);
  metacell::tools::add_info(app, exit_code);
  metacell::tools::add_verify(app, exit_code);
  metacell::tools::add_stab(app, exit_code);
  metacell::tools::add_compare(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "metacell: error: " << e.what() << "\n";
    return 1;
  }
  return exit_code;
}
