// robocut-ft-calib record: static poses for the gravity fit, with robocutd stopped.
#pragma once

namespace robocut::ftcalib {

/// argv[0] is "record". Exit codes: 0 written, 1 not enough poses, 2 configuration or I/O.
int record_main(int argc, char** argv);

}  // namespace robocut::ftcalib
