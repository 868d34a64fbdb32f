//! rmw_zenoh's wire conventions (ros2/rmw_zenoh docs/design.md, `liveliness_utils.cpp`,
//! `attachment_helpers.cpp`): the key expression of a topic or service, the liveliness token of
//! a node and of each entity, the entity GID, and the attachment on each put, query and reply.

/// The hermetic prefix of rmw_zenoh's liveliness tokens.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// The GID every rmw_zenoh entity has: 16 bytes (`RMW_GID_STORAGE_SIZE` since Iron).
pub type Gid = [u8; 16];

/// What an entity is, as its token's kind chunk says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    Node,
    Publisher,
    Subscription,
    Service,
    Client,
}

impl EntityKind {
    pub fn chunk(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
            EntityKind::Service => "SS",
            EntityKind::Client => "SC",
        }
    }
}

/// `/` replaced by `%` (an empty name, or `/` alone, becomes `%`).
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// Strips one leading and one trailing `/`.
fn strip_slashes(name: &str) -> &str {
    let name = name.strip_prefix('/').unwrap_or(name);
    name.strip_suffix('/').unwrap_or(name)
}

/// `<domain_id>/<fully qualified name without its outer slashes>/<DDS type>/<type hash>`.
pub fn topic_keyexpr(domain_id: u32, fqn: &str, dds_type: &str, type_hash: &str) -> String {
    format!("{domain_id}/{}/{dds_type}/{type_hash}", strip_slashes(fqn))
}

/// The QoS chunk of a token for reliable, volatile, keep-last `depth` (the rest at rmw_zenoh's
/// defaults, which `qos_to_keyexpr` leaves empty): `::,<depth>:,:,:,,`.
pub fn qos_chunk(depth: u32) -> String {
    format!("::,{depth}:,:,:,,")
}

/// The node a token belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    pub domain_id: u32,
    /// The Zenoh session id, as the session prints it.
    pub zid: String,
    /// The node's id within its session.
    pub node_id: u32,
    /// `/` or `/a/b`.
    pub namespace: String,
    pub name: String,
}

impl NodeName {
    fn prefix(&self, entity_id: u32, kind: EntityKind) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{entity_id}/{}/%/{}/{}",
            self.domain_id,
            self.zid,
            self.node_id,
            kind.chunk(),
            // An empty enclave is `%`; the root namespace `/` is `%` too.
            mangle(&self.namespace),
            self.name
        )
    }

    /// The node's own token.
    pub fn node_token(&self) -> String {
        self.prefix(self.node_id, EntityKind::Node)
    }

    /// The token of a publisher, subscription, service or client of this node.
    pub fn entity_token(
        &self,
        entity_id: u32,
        kind: EntityKind,
        fqn: &str,
        dds_type: &str,
        type_hash: &str,
        depth: u32,
    ) -> String {
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(entity_id, kind),
            mangle(fqn),
            mangle(dds_type),
            mangle(type_hash),
            qos_chunk(depth)
        )
    }

    /// The fully qualified name of `relative` under this node's namespace.
    pub fn qualify(&self, relative: &str) -> String {
        if self.namespace == "/" {
            format!("/{relative}")
        } else {
            format!("{}/{relative}", self.namespace)
        }
    }
}

/// An entity's GID, as rmw_zenoh derives it (`liveliness_utils.cpp`): the XXH3-128 of its
/// liveliness token, the low 64 bits then the high 64 bits, each little-endian (the 128-bit
/// value's little-endian bytes). So the GID a ROS tool computes from the face's token is the
/// one in the face's attachments.
pub fn gid_of(token: &str) -> Gid {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

/// The attachment of a put, a query or a reply: sequence number, source timestamp (ns since the
/// UNIX epoch) and GID, in zenoh-ext's serialization (two little-endian i64, then the GID as a
/// sequence: its length 16 as a LEB128 byte and its 16 bytes): 33 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub sequence_number: i64,
    pub source_timestamp_ns: i64,
    pub gid: Gid,
}

/// Length of an encoded [`Attachment`].
pub const ATTACHMENT_BYTES: usize = 33;

impl Attachment {
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(ATTACHMENT_BYTES);
        out.extend_from_slice(&self.sequence_number.to_le_bytes());
        out.extend_from_slice(&self.source_timestamp_ns.to_le_bytes());
        out.push(16);
        out.extend_from_slice(&self.gid);
        out
    }

    /// Decodes an attachment, or says why it is not one.
    pub fn decode(bytes: &[u8]) -> Result<Attachment, String> {
        if bytes.len() != ATTACHMENT_BYTES {
            return Err(format!(
                "the attachment is {} bytes, not {ATTACHMENT_BYTES} (i64 sequence number, i64 timestamp, GID of 16)",
                bytes.len()
            ));
        }
        if bytes[16] != 16 {
            return Err(format!(
                "the attachment's GID length is {}, not 16",
                bytes[16]
            ));
        }
        let mut seq = [0u8; 8];
        seq.copy_from_slice(&bytes[..8]);
        let mut ts = [0u8; 8];
        ts.copy_from_slice(&bytes[8..16]);
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&bytes[17..]);
        Ok(Attachment {
            sequence_number: i64::from_le_bytes(seq),
            source_timestamp_ns: i64::from_le_bytes(ts),
            gid,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_tokens_have_rmw_zenohs_form() {
        // Proves the formats against the examples of rmw_zenoh's docs/design.md.
        let chatter = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";
        assert_eq!(
            topic_keyexpr(
                0,
                "/robot1/chatter",
                "std_msgs::msg::dds_::String_",
                chatter
            ),
            format!("0/robot1/chatter/std_msgs::msg::dds_::String_/{chatter}")
        );
        let talker = NodeName {
            domain_id: 2,
            zid: "8b20917502ee955ac4476e0266340d5c".into(),
            node_id: 0,
            namespace: "/".into(),
            name: "talker".into(),
        };
        assert_eq!(
            talker.node_token(),
            "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%/talker"
        );
        assert_eq!(
            talker.entity_token(
                10,
                EntityKind::Publisher,
                "/chatter",
                "std_msgs::msg::dds_::String_",
                chatter,
                7
            ),
            format!(
                "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/{chatter}/::,7:,:,:,,"
            )
        );
        let namespaced = NodeName {
            namespace: "/r0".into(),
            ..talker
        };
        assert_eq!(namespaced.qualify("navchain/status"), "/r0/navchain/status");
        assert!(namespaced.node_token().ends_with("/NN/%/%r0/talker"));
    }

    #[test]
    fn attachments_round_trip_in_33_bytes() {
        let a = Attachment {
            sequence_number: 5,
            source_timestamp_ns: 1_700_000_000_000_000_000,
            gid: [7; 16],
        };
        let bytes = a.encode();
        assert_eq!(bytes.len(), 33);
        assert_eq!(&bytes[..8], &5i64.to_le_bytes());
        assert_eq!(bytes[16], 16);
        assert_eq!(Attachment::decode(&bytes).unwrap(), a);
        assert!(Attachment::decode(&bytes[..32]).is_err());
        let mut bad = bytes.clone();
        bad[16] = 24;
        assert!(Attachment::decode(&bad).is_err());
    }

    #[test]
    fn gids_are_xxh3_128_low_half_first() {
        // Proves the hash and the byte order on XXH3-128's reference value for the empty input
        // (xxHash's sanity tests: low 0x6001C324468D497F, high 0x99AA06D3014798D8).
        let mut expect = [0u8; 16];
        expect[..8].copy_from_slice(&0x6001_C324_468D_497Fu64.to_le_bytes());
        expect[8..].copy_from_slice(&0x99AA_06D3_0147_98D8u64.to_le_bytes());
        assert_eq!(gid_of(""), expect);
    }

    #[test]
    fn gids_differ_per_token_and_stay_per_token() {
        let a = gid_of("@ros2_lv/0/z/0/1/MP/%/%/n/%a/T/H/::,10:,:,:,,");
        let b = gid_of("@ros2_lv/0/z/0/2/MP/%/%/n/%b/T/H/::,10:,:,:,,");
        assert_ne!(a, b);
        assert_eq!(a, gid_of("@ros2_lv/0/z/0/1/MP/%/%/n/%a/T/H/::,10:,:,:,,"));
    }
}
