//! The Scout Mini CAN protocol: pure frame encode/decode and the control-mode state
//! machine. (Filled in by the firmware work, issue 3.)
