//! The safety state machine: decides what may be sent, time passed in.
//! (Filled in by the firmware work, issue 3.)
