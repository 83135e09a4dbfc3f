# cli.version_names_the_built_revision: `aclm --version` names the source tree's current git
# revision (generated at build time, toolchain/cmake/AclmGitRevision.cmake). With a revision
# taken at configure time this fails after any commit built without a reconfigure.
#   cmake -DCMD=<aclm> -DSRC=<source dir> -P expect_version_revision.cmake
execute_process(COMMAND git -C "${SRC}" rev-parse --short=12 HEAD OUTPUT_VARIABLE rev
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_rc)
execute_process(COMMAND "${CMD}" --version OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "aclm --version exited ${rc}: ${out}${err}")
endif()
if(NOT git_rc EQUAL 0)
  set(rev "unknown")  # no git here: the binary must say so rather than name some revision
endif()
# "<rev>," or "<rev>-dirty," (built with uncommitted changes).
string(FIND "${out}" "(git ${rev}" pos)
if(pos EQUAL -1)
  message(FATAL_ERROR "aclm --version printed '${out}', expected it to name git revision ${rev} "
                      "(rebuild after a commit: the revision is read at build time)")
endif()
message(STATUS "aclm --version: ${out}")
