//! Wire formats: postcard messages for people tracks, the local map and telemetry, and
//! their authentication. (Filled in by the firmware work, issue 3.)
