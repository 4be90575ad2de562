//! fruitcount-planner: viewpoints, a collision-free roadmap around the shelves, the TSP tour
//! and a time-optimal trajectory. It takes obstacles, viewpoints and limits as plain data and
//! knows nothing of the simulator.
//!
//! The planner is built in the issue "Planner: viewpoints, a collision-free roadmap, the TSP
//! tour and a time-optimal trajectory"; this crate is the workspace's place for it.
