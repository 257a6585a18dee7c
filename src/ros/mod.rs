//! The ROS 1 face of the system (rosrust): message types and the live node. An adapter at the edge:
//! nothing in the estimator sees a ROS type.
pub mod msgs;
pub mod node;
pub mod seq_gaps;
pub mod tcpros_in;
pub mod xmlrpc_call;
