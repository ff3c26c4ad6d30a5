// batvision <command>: the one command-line entry point.
// Exit codes: 0 success, 1 bad input or a failed operation (one line on stderr says which file and
// what is wrong), 2 a usage error (unknown command or flag), 3 an internal error (a bug), 128 + the
// signal when SIGTERM or SIGINT stopped a long job after it saved what resumes it (143, 130).
#include <cstdio>
#include <exception>
#include <new>
#include <stdexcept>
#include <string>
#include <system_error>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/log.h"
#include "bv/core/stop.h"

#include "commands.h"

namespace {

std::string commandLine(int argc, char** argv) {
  std::string line = "batvision";
  for (int i = 1; i < argc; ++i) line += std::string(" ") + argv[i];
  return line.size() > 400 ? line.substr(0, 400) + " ..." : line;
}

}  // namespace

int main(int argc, char** argv) {
  bv::startSignalWatcher();  // before any thread: SIGTERM and SIGINT never interrupt a compute thread
  CLI::App app{"batvision: simulate two-ear echoes in office scenes and learn depth from them"};
  app.set_version_flag("--version", bv::app::versionText());
  app.require_subcommand(0, 1);
  app.fallthrough();  // -q and -v also after the command: batvision simulate ... -q
  bool verbose = false;
  bool quiet = false;
  app.add_flag("-v,--verbose", verbose, "Print debug messages");
  app.add_flag("-q,--quiet", quiet, "Print warnings and errors only");

  try {
    bv::app::setCommandLine(argc, argv);  // a training command does not return from here
  } catch (const std::exception& e) {
    std::fprintf(stderr, "batvision: error: %s\n", e.what());
    return 1;
  }
  std::vector<bv::app::Command> commands;
  try {
    commands = bv::app::registerCommands(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "batvision: %s\nRun 'batvision --help' for usage.\n", e.what());
    return 2;
  }

  bv::log::init(verbose ? bv::log::Level::Debug : quiet ? bv::log::Level::Warn : bv::log::Level::Info);
  try {
    for (const auto& command : commands)
      if (command.cli->parsed()) return command.run();
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const bv::Interrupted& e) {
    // SIGTERM or SIGINT: what resumes the job was saved (the message says what and how).
    std::fprintf(stderr, "batvision: %s\n", e.what());
    return e.exitCode();
  } catch (const bv::CheckFailure& e) {
    std::fprintf(stderr, "batvision: internal error (a bug, please report it): %s\n", e.what());
    return 3;
  } catch (const std::bad_alloc& e) {
    // Requests known to need too much memory are refused up front with the estimate; this one
    // slipped through, so say what ran and what to do, not only "std::bad_alloc".
    std::fprintf(
        stderr,
        "batvision: error: out of memory in '%s' (%s): a size in its options, config or input files needs more "
        "memory than is free; make it smaller or free memory (with plenty free, please report the command "
        "line: such a request should be refused up front with its estimate)\n",
        commandLine(argc, argv).c_str(), e.what());
    return 1;
  } catch (const std::system_error& e) {
    if (e.code() != std::errc::resource_unavailable_try_again) {
      std::fprintf(stderr, "batvision: error: %s\n", e.what());
      return 1;
    }
    std::fprintf(stderr,
                 "batvision: error: cannot start a thread in '%s' (%s): out of memory for its stack, or the process "
                 "limit (ulimit -u) is reached; free memory or use fewer threads (--threads)\n",
                 commandLine(argc, argv).c_str(), e.what());
    return 1;
  } catch (const std::length_error& e) {
    std::fprintf(
        stderr,
        "batvision: error: a size too large to hold in '%s' (%s): a size in its options, config or input files "
        "is far beyond what the command can handle (please report the command line)\n",
        commandLine(argc, argv).c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "batvision: error: %s\n", e.what());
    return 1;
  }
}
