//! The redb-backed store: one atomic write transaction per finalized block, a checksum on every
//! record, and a full verification when the store is opened.

use std::path::{Path, PathBuf};

use navchain_core::Hash;
use redb::backends::FileBackend;
use redb::{
    Builder, ConcurrencyMode, Database, DatabaseError, ReadOnlyDatabase, ReadTransaction,
    ReadableDatabase, ReadableTable, ReadableTableMetadata, StorageBackend, StorageError,
    TableDefinition, TransactionError,
};

use crate::error::StoreError;
use crate::record;

/// Finalized blocks by height. Payload: `hash || parent || block bytes`.
const BLOCKS: TableDefinition<u64, &[u8]> = TableDefinition::new("blocks");
/// Commit certificates by height (the ledger's encoding, opaque here).
const CERTIFICATES: TableDefinition<u64, &[u8]> = TableDefinition::new("certificates");
/// State snapshots by height; only the newest `SNAPSHOTS_RETAINED` are kept.
const SNAPSHOTS: TableDefinition<u64, &[u8]> = TableDefinition::new("snapshots");
/// Format version, anchor, tip and the host's consensus record.
const META: TableDefinition<&str, &[u8]> = TableDefinition::new("meta");

const META_FORMAT: &str = "format";
const META_ANCHOR: &str = "anchor";
const META_TIP: &str = "tip";
const META_CONSENSUS: &str = "consensus";

/// Version of the table layout. A store of another version is refused, never migrated in place.
pub const STORE_FORMAT_VERSION: u32 = 1;

/// How many state snapshots are kept (the newest ones). Older snapshots are deleted in the same
/// transaction that adds a new one, so the file does not grow with the state size times height.
pub const SNAPSHOTS_RETAINED: u64 = 8;

/// Largest payload of one record (block, certificate, snapshot or consensus record).
pub const RECORD_PAYLOAD_BYTES_MAX: usize = 64 * 1024 * 1024;

/// Bytes of a block hash.
pub const HASH_BYTES: usize = 32;

/// A (height, hash) point of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Link {
    pub height: u64,
    pub hash: Hash,
}

/// Everything written for one finalized block, in one atomic transaction.
#[derive(Debug, Clone, Copy)]
pub struct Finalized<'a> {
    pub height: u64,
    pub hash: Hash,
    pub parent: Hash,
    pub block: &'a [u8],
    pub certificate: &'a [u8],
    pub state: &'a [u8],
}

/// A block as read back (checksum verified).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredBlock {
    pub height: u64,
    pub hash: Hash,
    pub parent: Hash,
    pub bytes: Vec<u8>,
}

/// What `verify` checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VerifyReport {
    pub anchor: Link,
    pub tip: Link,
    pub blocks: u64,
    pub certificates: u64,
    pub snapshots: u64,
}

/// The redb database of a store: writable (the node), or read-only (tools).
enum Db {
    Write(Database),
    Read(ReadOnlyDatabase),
}

impl std::fmt::Debug for Db {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Db::Write(_) => "Db::Write",
            Db::Read(_) => "Db::Read",
        })
    }
}

/// An open store. Writes go through `&mut self`; a failed write poisons the handle.
#[derive(Debug)]
pub struct Store {
    db: Db,
    path: PathBuf,
    anchor: Link,
    tip: Link,
    poisoned: Option<String>,
    /// Whether redb repaired the file when it was opened (it was not closed cleanly).
    repaired: bool,
}

/// Most memory redb may hold for one store (its read cache and write buffer together). redb's
/// default is 1 GiB, and it keeps what it writes: a node's memory grew with its chain, about
/// 300 bytes per finalized transaction (1.2 MB/s at 4,000 tx/s), until that bound. A node reads
/// back only recent blocks (catch-up answers) and the tip; the OS page cache holds the rest.
pub const CACHE_BYTES_MAX: usize = 64 << 20;

/// The redb settings of every store: one writer process, any number of read-only readers
/// beside it (so `navchain inspect` reads a running node's store without touching it), the
/// checksum of every page of the committed trees verified on open (a damaged file is an error,
/// never a panic or a silent repair of what redb did not write), and a bounded cache.
fn builder() -> Builder {
    let mut builder = Builder::new();
    builder
        .set_concurrency_mode(ConcurrencyMode::SingleWriter)
        .set_check_integrity_on_open(true)
        .set_cache_size(CACHE_BYTES_MAX);
    builder
}

/// The store error of a failed redb open.
fn open_error(path: &Path, error: DatabaseError) -> StoreError {
    match error {
        DatabaseError::UpgradeRequired(version) => StoreError::OldFormat {
            path: path.to_path_buf(),
            version,
        },
        DatabaseError::DatabaseAlreadyOpen | DatabaseError::LockProtocolMismatch => {
            StoreError::InUse {
                path: path.to_path_buf(),
            }
        }
        DatabaseError::RepairAborted => StoreError::NeedsRepair {
            path: path.to_path_buf(),
        },
        DatabaseError::Storage(StorageError::Corrupted(detail)) => StoreError::Corrupt {
            path: path.to_path_buf(),
            table: "redb",
            key: "file".into(),
            detail,
        },
        DatabaseError::Storage(StorageError::Io(io))
            if io.kind() == std::io::ErrorKind::UnexpectedEof =>
        {
            StoreError::Corrupt {
                path: path.to_path_buf(),
                table: "redb",
                key: "file".into(),
                detail: format!("the file ends before its contents do (truncated?): {io}"),
            }
        }
        other => StoreError::Database {
            path: path.to_path_buf(),
            action: "opening the database",
            message: other.to_string(),
        },
    }
}

/// Runs an open of the file at `path`; a panic inside redb on a damaged file becomes
/// [`StoreError::Corrupt`] naming it.
fn guarded_open(
    path: &Path,
    open: impl FnOnce() -> Result<Store, StoreError>,
) -> Result<Store, StoreError> {
    crate::guard::guarded(open).unwrap_or_else(|message| {
        Err(StoreError::Corrupt {
            path: path.to_path_buf(),
            table: "redb",
            key: "file".into(),
            detail: format!("redb failed while reading it: {message}"),
        })
    })
}

/// redb's file header: its magic number, then the "god byte" whose bit `RECOVERY_REQUIRED` a
/// writer sets while it has the file open and clears when it closes it cleanly (redb 5
/// `tree_store/page_store/header.rs`). Read before opening, it says whether the last writer was
/// killed.
const REDB_MAGIC: [u8; 9] = [b'r', b'e', b'd', b'b', 0x1A, 0x0A, 0xA9, 0x0D, 0x0A];
const REDB_RECOVERY_REQUIRED: u8 = 2;

/// Whether the last writer of the redb file at `path` did not close it cleanly.
fn closed_uncleanly(path: &Path) -> bool {
    let mut header = [0u8; REDB_MAGIC.len() + 1];
    std::fs::File::open(path)
        .and_then(|mut file| std::io::Read::read_exact(&mut file, &mut header))
        .is_ok_and(|()| {
            header[..REDB_MAGIC.len()] == REDB_MAGIC
                && header[REDB_MAGIC.len()] & REDB_RECOVERY_REQUIRED != 0
        })
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn db_error<E: std::fmt::Display>(path: &Path, action: &'static str) -> impl Fn(E) -> StoreError {
    let path = path.to_path_buf();
    move |error| StoreError::Database {
        path: path.clone(),
        action,
        message: error.to_string(),
    }
}

fn encode_link(link: &Link) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + HASH_BYTES);
    out.extend_from_slice(&link.height.to_le_bytes());
    out.extend_from_slice(&link.hash.0);
    out
}

fn decode_link(bytes: &[u8]) -> Option<Link> {
    if bytes.len() != 8 + HASH_BYTES {
        return None;
    }
    let height = u64::from_le_bytes(bytes[..8].try_into().ok()?);
    let hash = Hash(bytes[8..].try_into().ok()?);
    Some(Link { height, hash })
}

fn decode_block(height: u64, payload: &[u8]) -> Option<StoredBlock> {
    if payload.len() < 2 * HASH_BYTES {
        return None;
    }
    Some(StoredBlock {
        height,
        hash: Hash(payload[..HASH_BYTES].try_into().ok()?),
        parent: Hash(payload[HASH_BYTES..2 * HASH_BYTES].try_into().ok()?),
        bytes: payload[2 * HASH_BYTES..].to_vec(),
    })
}

impl Store {
    /// Creates a new store at `path`, anchored at `anchor` (the genesis: height and hash). Fails if
    /// any file already exists at `path`.
    pub fn create(path: &Path, anchor: Link) -> Result<Store, StoreError> {
        // create_new: never initialise over an existing file, even an empty one.
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|source| match source.kind() {
                std::io::ErrorKind::AlreadyExists => StoreError::AlreadyExists {
                    path: path.to_path_buf(),
                },
                _ => StoreError::Io {
                    path: path.to_path_buf(),
                    action: "creating the store file",
                    source,
                },
            })?;
        let db = builder()
            .create_with_backend(FileBackend::new(file))
            .map_err(db_error(path, "creating the database"))?;
        Self::initialise(db, path.to_path_buf(), anchor)
    }

    /// Creates a store on any redb backend (an in-memory one for simulations and tests).
    pub fn create_with_backend(
        backend: impl StorageBackend,
        anchor: Link,
    ) -> Result<Store, StoreError> {
        let path = PathBuf::from("<backend>");
        let db = Builder::new()
            .create_with_backend(backend)
            .map_err(db_error(&path, "creating the database"))?;
        Self::initialise(db, path, anchor)
    }

    fn initialise(db: Database, path: PathBuf, anchor: Link) -> Result<Store, StoreError> {
        let txn = db
            .begin_write()
            .map_err(db_error(&path, "beginning the initial transaction"))?;
        {
            let mut meta = txn
                .open_table(META)
                .map_err(db_error(&path, "creating table meta"))?;
            let put = |meta: &mut redb::Table<&str, &[u8]>, key: &str, payload: &[u8]| {
                meta.insert(
                    key,
                    record::seal("meta", key.as_bytes(), payload).as_slice(),
                )
                .map(|_| ())
                .map_err(db_error(&path, "writing meta"))
            };
            put(&mut meta, META_FORMAT, &STORE_FORMAT_VERSION.to_le_bytes())?;
            put(&mut meta, META_ANCHOR, &encode_link(&anchor))?;
            put(&mut meta, META_TIP, &encode_link(&anchor))?;
            for table in [BLOCKS, CERTIFICATES, SNAPSHOTS] {
                txn.open_table(table)
                    .map_err(db_error(&path, "creating a table"))?;
            }
        }
        txn.commit()
            .map_err(db_error(&path, "committing the initial transaction"))?;
        Ok(Store {
            db: Db::Write(db),
            path,
            anchor,
            tip: anchor,
            poisoned: None,
            repaired: false,
        })
    }

    /// Opens an existing store for writing and verifies all of it (every page checksum of
    /// redb's committed trees, every record checksum, every chain link, the tip). Any fault is
    /// an error. A file that was not closed cleanly (the node was killed) is repaired by redb
    /// from its last commit, and [`Store::repaired`] says so; a store of redb 2 is
    /// [`StoreError::OldFormat`] ([`crate::migrate_from_redb2`] converts it).
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        Self::check_file(path)?;
        let unclean = closed_uncleanly(path);
        let mut store = guarded_open(path, || {
            let db = builder().open(path).map_err(|e| open_error(path, e))?;
            Self::from_database(Db::Write(db), path.to_path_buf())
        })?;
        store.repaired = unclean;
        Ok(store)
    }

    /// Opens an existing store read-only and verifies it as [`Store::open`] does, without
    /// writing a byte, even to a file that was not closed cleanly or that a node has open.
    /// Writes return [`StoreError::ReadOnly`].
    pub fn open_read_only(path: &Path) -> Result<Store, StoreError> {
        Self::check_file(path)?;
        guarded_open(path, || {
            let db = builder()
                .open_read_only(path)
                .map_err(|e| open_error(path, e))?;
            Self::from_database(Db::Read(db), path.to_path_buf())
        })
    }

    /// Whether redb repaired the file on open because it was not closed cleanly.
    pub fn repaired(&self) -> bool {
        self.repaired
    }

    /// A regular, non-empty file at `path`.
    fn check_file(path: &Path) -> Result<(), StoreError> {
        let metadata = std::fs::metadata(path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => StoreError::NotFound {
                path: path.to_path_buf(),
            },
            _ => StoreError::Io {
                path: path.to_path_buf(),
                action: "reading the store file's metadata",
                source,
            },
        })?;
        if metadata.is_dir() {
            return Err(StoreError::NotAFile {
                path: path.to_path_buf(),
            });
        }
        if metadata.len() == 0 {
            return Err(StoreError::EmptyFile {
                path: path.to_path_buf(),
            });
        }
        Ok(())
    }

    /// Opens the store at `path` if a file exists there (checking it belongs to `anchor`), or
    /// creates it.
    pub fn open_or_create(path: &Path, anchor: Link) -> Result<Store, StoreError> {
        if path.exists() {
            let store = Self::open(path)?;
            if store.anchor != anchor {
                return Err(StoreError::AnchorMismatch {
                    path: path.to_path_buf(),
                    stored_height: store.anchor.height,
                    stored_hash: store.anchor.hash.to_hex(),
                    expected_height: anchor.height,
                    expected_hash: anchor.hash.to_hex(),
                });
            }
            Ok(store)
        } else {
            Self::create(path, anchor)
        }
    }

    fn from_database(db: Db, path: PathBuf) -> Result<Store, StoreError> {
        let mut store = Store {
            db,
            path,
            anchor: Link {
                height: 0,
                hash: Hash::ZERO,
            },
            tip: Link {
                height: 0,
                hash: Hash::ZERO,
            },
            poisoned: None,
            repaired: false,
        };
        let report = store.verify()?;
        store.anchor = report.anchor;
        store.tip = report.tip;
        Ok(store)
    }

    /// The path the store was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The genesis point the chain starts from.
    pub fn anchor(&self) -> Link {
        self.anchor
    }

    /// The last finalized block stored (the anchor when none is).
    pub fn tip(&self) -> Link {
        self.tip
    }

    fn corrupt(
        &self,
        table: &'static str,
        key: String,
        detail: impl std::fmt::Display,
    ) -> StoreError {
        StoreError::Corrupt {
            path: self.path.clone(),
            table,
            key,
            detail: detail.to_string(),
        }
    }

    fn check_size(&self, what: &'static str, len_bytes: usize) -> Result<(), StoreError> {
        if len_bytes > RECORD_PAYLOAD_BYTES_MAX {
            return Err(StoreError::TooLarge {
                path: self.path.clone(),
                what,
                len_bytes,
                max_bytes: RECORD_PAYLOAD_BYTES_MAX,
            });
        }
        Ok(())
    }

    fn check_writable(&self) -> Result<&Database, StoreError> {
        if let Some(cause) = &self.poisoned {
            return Err(StoreError::Poisoned {
                path: self.path.clone(),
                cause: cause.clone(),
            });
        }
        match &self.db {
            Db::Write(db) => Ok(db),
            Db::Read(_) => Err(StoreError::ReadOnly {
                path: self.path.clone(),
            }),
        }
    }

    fn begin_read(&self) -> Result<ReadTransaction, StoreError> {
        let read = match &self.db {
            Db::Write(db) => db.begin_read(),
            Db::Read(db) => db.begin_read(),
        };
        read.map_err(|e: TransactionError| StoreError::Database {
            path: self.path.clone(),
            action: "beginning a read",
            message: e.to_string(),
        })
    }

    /// Writes one finalized block with its certificate and the state after it, in one atomic
    /// transaction, durable when this returns. The block must extend the tip.
    pub fn put_finalized(&mut self, finalized: &Finalized<'_>) -> Result<(), StoreError> {
        self.check_writable()?;
        if finalized.height != self.tip.height + 1 {
            return Err(StoreError::HeightNotNext {
                path: self.path.clone(),
                height: finalized.height,
                tip_height: self.tip.height,
            });
        }
        if finalized.parent != self.tip.hash {
            return Err(StoreError::ParentMismatch {
                path: self.path.clone(),
                height: finalized.height,
                parent: finalized.parent.to_hex(),
                tip_hash: self.tip.hash.to_hex(),
            });
        }
        self.check_size("block", finalized.block.len() + 2 * HASH_BYTES)?;
        self.check_size("certificate", finalized.certificate.len())?;
        self.check_size("state snapshot", finalized.state.len())?;
        let tip = Link {
            height: finalized.height,
            hash: finalized.hash,
        };
        match self.write_finalized(finalized, &tip) {
            Ok(()) => {
                self.tip = tip;
                Ok(())
            }
            Err(error) => {
                // STYLE.md: a failed storage write is fatal for the handle, never retried blind.
                self.poisoned = Some(error.to_string());
                Err(error)
            }
        }
    }

    fn write_finalized(&self, finalized: &Finalized<'_>, tip: &Link) -> Result<(), StoreError> {
        let path = &self.path;
        let db = self.check_writable()?;
        let height = finalized.height;
        let key = height.to_be_bytes();
        let mut block_payload = Vec::with_capacity(2 * HASH_BYTES + finalized.block.len());
        block_payload.extend_from_slice(&finalized.hash.0);
        block_payload.extend_from_slice(&finalized.parent.0);
        block_payload.extend_from_slice(finalized.block);
        let txn = db
            .begin_write()
            .map_err(db_error(path, "beginning a block transaction"))?;
        {
            let mut blocks = txn
                .open_table(BLOCKS)
                .map_err(db_error(path, "opening table blocks"))?;
            let previous = blocks
                .insert(
                    height,
                    record::seal("blocks", &key, &block_payload).as_slice(),
                )
                .map_err(db_error(path, "writing a block"))?;
            if previous.is_some() {
                // The tip check above makes this impossible unless the file changed under us.
                return Err(self.corrupt(
                    "blocks",
                    height.to_string(),
                    "a block already existed above the tip",
                ));
            }
            let mut certificates = txn
                .open_table(CERTIFICATES)
                .map_err(db_error(path, "opening table certificates"))?;
            certificates
                .insert(
                    height,
                    record::seal("certificates", &key, finalized.certificate).as_slice(),
                )
                .map_err(db_error(path, "writing a certificate"))?;
            let mut snapshots = txn
                .open_table(SNAPSHOTS)
                .map_err(db_error(path, "opening table snapshots"))?;
            snapshots
                .insert(
                    height,
                    record::seal("snapshots", &key, finalized.state).as_slice(),
                )
                .map_err(db_error(path, "writing a state snapshot"))?;
            if let Some(old) = height.checked_sub(SNAPSHOTS_RETAINED) {
                snapshots
                    .remove(old)
                    .map_err(db_error(path, "pruning an old snapshot"))?;
            }
            let mut meta = txn
                .open_table(META)
                .map_err(db_error(path, "opening table meta"))?;
            meta.insert(
                META_TIP,
                record::seal("meta", META_TIP.as_bytes(), &encode_link(tip)).as_slice(),
            )
            .map_err(db_error(path, "writing the tip"))?;
        }
        txn.commit()
            .map_err(db_error(path, "committing a block transaction"))
    }

    /// Records the host's consensus state (for example its last signed vote, so that a restart
    /// never signs a conflicting one). Durable when this returns.
    pub fn put_consensus(&mut self, payload: &[u8]) -> Result<(), StoreError> {
        let db = self.check_writable()?;
        self.check_size("consensus record", payload.len())?;
        let result = (|| {
            let txn = db
                .begin_write()
                .map_err(db_error(&self.path, "beginning a consensus transaction"))?;
            {
                let mut meta = txn
                    .open_table(META)
                    .map_err(db_error(&self.path, "opening table meta"))?;
                meta.insert(
                    META_CONSENSUS,
                    record::seal("meta", META_CONSENSUS.as_bytes(), payload).as_slice(),
                )
                .map_err(db_error(&self.path, "writing the consensus record"))?;
            }
            txn.commit()
                .map_err(db_error(&self.path, "committing the consensus record"))
        })();
        if let Err(error) = &result {
            self.poisoned = Some(error.to_string());
        }
        result
    }

    /// The host's consensus record, if one was written.
    pub fn consensus(&self) -> Result<Option<Vec<u8>>, StoreError> {
        self.read_meta(META_CONSENSUS)
    }

    fn read_meta(&self, key: &'static str) -> Result<Option<Vec<u8>>, StoreError> {
        let txn = self.begin_read()?;
        let meta = txn
            .open_table(META)
            .map_err(db_error(&self.path, "opening table meta"))?;
        let Some(value) = meta
            .get(key)
            .map_err(db_error(&self.path, "reading meta"))?
        else {
            return Ok(None);
        };
        let payload = record::open("meta", key.as_bytes(), value.value())
            .map_err(|fault| self.corrupt("meta", key.to_string(), fault))?;
        Ok(Some(payload.to_vec()))
    }

    fn read_height(
        &self,
        table: TableDefinition<u64, &[u8]>,
        name: &'static str,
        height: u64,
    ) -> Result<Option<Vec<u8>>, StoreError> {
        let txn = self.begin_read()?;
        let table = txn
            .open_table(table)
            .map_err(db_error(&self.path, "opening a table"))?;
        let Some(value) = table
            .get(height)
            .map_err(db_error(&self.path, "reading a record"))?
        else {
            return Ok(None);
        };
        let payload = record::open(name, &height.to_be_bytes(), value.value())
            .map_err(|fault| self.corrupt(name, height.to_string(), fault))?;
        Ok(Some(payload.to_vec()))
    }

    /// The block at `height`, checksum verified.
    pub fn block(&self, height: u64) -> Result<Option<StoredBlock>, StoreError> {
        let Some(payload) = self.read_height(BLOCKS, "blocks", height)? else {
            return Ok(None);
        };
        decode_block(height, &payload).map(Some).ok_or_else(|| {
            self.corrupt(
                "blocks",
                height.to_string(),
                "payload shorter than two hashes",
            )
        })
    }

    /// The certificate of the block at `height`, checksum verified.
    pub fn certificate(&self, height: u64) -> Result<Option<Vec<u8>>, StoreError> {
        self.read_height(CERTIFICATES, "certificates", height)
    }

    /// The state snapshot after the block at `height`, if still retained.
    pub fn snapshot(&self, height: u64) -> Result<Option<Vec<u8>>, StoreError> {
        self.read_height(SNAPSHOTS, "snapshots", height)
    }

    /// Verifies the whole store: format, anchor, tip, every record's checksum, contiguous heights
    /// from anchor to tip, every parent link, a certificate per block and the tip's snapshot.
    pub fn verify(&self) -> Result<VerifyReport, StoreError> {
        let format = self
            .read_meta(META_FORMAT)?
            .ok_or_else(|| self.corrupt("meta", META_FORMAT.into(), "missing"))?;
        let expected = STORE_FORMAT_VERSION.to_le_bytes();
        if format != expected {
            return Err(self.corrupt(
                "meta",
                META_FORMAT.into(),
                format!(
                    "format {}, this build reads {}",
                    hex(&format),
                    hex(&expected)
                ),
            ));
        }
        let link = |key: &'static str| -> Result<Link, StoreError> {
            let bytes = self
                .read_meta(key)?
                .ok_or_else(|| self.corrupt("meta", key.into(), "missing"))?;
            decode_link(&bytes).ok_or_else(|| {
                self.corrupt(
                    "meta",
                    key.into(),
                    format!("{} bytes, expected 40", bytes.len()),
                )
            })
        };
        let anchor = link(META_ANCHOR)?;
        let tip = link(META_TIP)?;
        if tip.height < anchor.height {
            return Err(self.corrupt(
                "meta",
                META_TIP.into(),
                format!(
                    "tip height {} below anchor height {}",
                    tip.height, anchor.height
                ),
            ));
        }
        let blocks = self.verify_blocks(&anchor, &tip)?;
        let certificates =
            self.verify_heights(CERTIFICATES, "certificates", &anchor, &tip, true)?;
        let snapshots = self.verify_heights(SNAPSHOTS, "snapshots", &anchor, &tip, false)?;
        if tip.height > anchor.height && self.snapshot(tip.height)?.is_none() {
            return Err(self.corrupt(
                "snapshots",
                tip.height.to_string(),
                "the tip has no state snapshot",
            ));
        }
        // The consensus record is checksummed like the rest; read it to verify it.
        self.read_meta(META_CONSENSUS)?;
        Ok(VerifyReport {
            anchor,
            tip,
            blocks,
            certificates,
            snapshots,
        })
    }

    fn verify_blocks(&self, anchor: &Link, tip: &Link) -> Result<u64, StoreError> {
        let txn = self.begin_read()?;
        let table = txn
            .open_table(BLOCKS)
            .map_err(db_error(&self.path, "opening table blocks"))?;
        let mut previous = *anchor;
        let mut count = 0u64;
        for entry in table
            .iter()
            .map_err(db_error(&self.path, "iterating table blocks"))?
        {
            let (key, value) = entry.map_err(db_error(&self.path, "reading table blocks"))?;
            let height = key.value();
            let payload = record::open("blocks", &height.to_be_bytes(), value.value())
                .map_err(|fault| self.corrupt("blocks", height.to_string(), fault))?;
            let block = decode_block(height, payload).ok_or_else(|| {
                self.corrupt(
                    "blocks",
                    height.to_string(),
                    "payload shorter than two hashes",
                )
            })?;
            if height != previous.height + 1 {
                return Err(self.corrupt(
                    "blocks",
                    height.to_string(),
                    format!(
                        "expected height {} next (heights not contiguous)",
                        previous.height + 1
                    ),
                ));
            }
            if block.parent != previous.hash {
                return Err(self.corrupt(
                    "blocks",
                    height.to_string(),
                    format!(
                        "parent {} does not match hash {} of height {}",
                        block.parent.to_hex(),
                        previous.hash.to_hex(),
                        previous.height
                    ),
                ));
            }
            previous = Link {
                height,
                hash: block.hash,
            };
            count += 1;
        }
        if previous != *tip {
            return Err(self.corrupt(
                "meta",
                META_TIP.into(),
                format!(
                    "tip says {}:{} but the last block is {}:{}",
                    tip.height,
                    tip.hash.to_hex(),
                    previous.height,
                    previous.hash.to_hex()
                ),
            ));
        }
        Ok(count)
    }

    fn verify_heights(
        &self,
        definition: TableDefinition<u64, &[u8]>,
        name: &'static str,
        anchor: &Link,
        tip: &Link,
        every_height: bool,
    ) -> Result<u64, StoreError> {
        let txn = self.begin_read()?;
        let table = txn
            .open_table(definition)
            .map_err(db_error(&self.path, "opening a table"))?;
        let len = table
            .len()
            .map_err(db_error(&self.path, "counting a table"))?;
        let expected = tip.height - anchor.height;
        if every_height && len != expected {
            return Err(self.corrupt(
                name,
                "*".into(),
                format!("{len} records, expected one per block ({expected})"),
            ));
        }
        let mut count = 0;
        for entry in table
            .iter()
            .map_err(db_error(&self.path, "iterating a table"))?
        {
            let (key, value) = entry.map_err(db_error(&self.path, "reading a table"))?;
            let height = key.value();
            if height <= anchor.height || height > tip.height {
                return Err(self.corrupt(
                    name,
                    height.to_string(),
                    format!("outside the chain {}..={}", anchor.height + 1, tip.height),
                ));
            }
            record::open(name, &height.to_be_bytes(), value.value())
                .map_err(|fault| self.corrupt(name, height.to_string(), fault))?;
            count += 1;
        }
        Ok(count)
    }
}
