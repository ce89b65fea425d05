use super::ActixPool;
use crate::test::{Pool, protocol_tests};

protocol_tests!(|k, work, share| -> Pool { Box::new(ActixPool::new(k, work, share).unwrap()) });
