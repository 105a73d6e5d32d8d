//! teleglove as an FMI 2.0 co-simulation FMU. Work in progress: see issue "The FMI 2.0 co-simulation FMU".
