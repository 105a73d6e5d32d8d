//! Synthetic glove data with ground truth. Work in progress: see issue "Glove emulator and sensor processing".
