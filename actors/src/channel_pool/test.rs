use super::ChannelPool;
use crate::test::{Pool, protocol_tests};

protocol_tests!(|k, work, share| -> Pool { Box::new(ChannelPool::new(k, work, share).unwrap()) });
