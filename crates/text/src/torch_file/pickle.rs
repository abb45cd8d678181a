//! A bounded reader for the pickles `torch.save` writes: the opcodes of protocols 2 to 5
//! that Python's pickler emits for dicts, lists, tuples, numbers, strings and bytes, plus
//! `BINPERSID` for tensor storages. Nothing is ever executed: a `GLOBAL` only names a
//! callable, and `REDUCE` builds something only for the few torch and collections names a
//! state dict needs (tensors, parameters, `OrderedDict`); every other call becomes an
//! opaque value that says what it would have called. Text-protocol opcodes and anything
//! unknown are refused with the opcode and its byte offset.
//!
//! Memory is bounded by the input: each opcode adds at most one value, strings and bytes
//! are slices of the input, and shared values (`BINGET`) are reference-counted, not
//! copied; containers live in an arena addressed by index, so a pickle that refers to
//! itself is a cycle of indices, not an infinite structure.

use std::collections::HashMap;
use std::rc::Rc;

use safetensors::Dtype;

/// A value on the unpickler's stack. Containers are indices into [`Pickle::objects`].
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    /// An integer wider than 64 bits (little-endian two's complement, as `LONG1` has it).
    BigInt(Rc<[u8]>),
    Float(f64),
    Str(Rc<str>),
    Bytes(Rc<[u8]>),
    Obj(usize),
}

/// Where a tensor's elements are: the storage a persistent id names.
#[derive(Clone, Debug, PartialEq)]
pub struct StorageRef {
    /// The key of the storage in the file (`data/<key>` in a zip, the legacy key).
    pub key: String,
    pub dtype: Dtype,
    /// Elements in the storage, as the persistent id says.
    pub numel: usize,
}

/// `torch._utils._rebuild_tensor_v2(storage, offset, size, stride, ...)`.
#[derive(Clone, Debug, PartialEq)]
pub struct TensorRef {
    pub storage: StorageRef,
    pub offset: usize,
    pub shape: Vec<usize>,
    pub stride: Vec<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Obj {
    List(Vec<Value>),
    Tuple(Vec<Value>),
    /// Insertion order kept, as Python's dict and `OrderedDict` do.
    Dict(Vec<(Value, Value)>),
    Storage(StorageRef),
    Tensor(TensorRef),
    /// A named callable (`GLOBAL`), not resolved to anything.
    Global {
        module: String,
        name: String,
    },
    /// What a call we do not make would have returned: the callable's dotted name.
    Opaque(String),
}

/// A whole pickle, read.
pub struct Pickle {
    pub objects: Vec<Obj>,
    pub root: Value,
    /// The byte after the `STOP` opcode (the legacy format puts pickles one after another).
    pub end: usize,
}

impl Pickle {
    pub fn obj(&self, v: &Value) -> Option<&Obj> {
        match v {
            Value::Obj(i) => self.objects.get(*i),
            _ => None,
        }
    }
}

/// Reads one pickle starting at `start`; errors name the opcode and its byte offset.
pub fn read(data: &[u8], start: usize) -> Result<Pickle, String> {
    if start >= data.len() {
        return Err(format!(
            "pickle byte {start}: the file ends here (cut short)"
        ));
    }
    let mut u = Unpickler {
        data,
        pos: start,
        stack: Vec::new(),
        marks: Vec::new(),
        memo: HashMap::new(),
        objects: Vec::new(),
    };
    let root = u.run()?;
    Ok(Pickle {
        objects: u.objects,
        root,
        end: u.pos,
    })
}

struct Unpickler<'a> {
    data: &'a [u8],
    pos: usize,
    stack: Vec<Value>,
    marks: Vec<usize>,
    memo: HashMap<u32, Value>,
    objects: Vec<Obj>,
}

/// The storage classes a persistent id names, and their element types.
fn storage_dtype(module: &str, name: &str) -> Option<Dtype> {
    if module != "torch" {
        return None;
    }
    Some(match name {
        "FloatStorage" => Dtype::F32,
        "DoubleStorage" => Dtype::F64,
        "HalfStorage" => Dtype::F16,
        "BFloat16Storage" => Dtype::BF16,
        "LongStorage" => Dtype::I64,
        "IntStorage" => Dtype::I32,
        "ShortStorage" => Dtype::I16,
        "CharStorage" => Dtype::I8,
        "ByteStorage" => Dtype::U8,
        "BoolStorage" => Dtype::BOOL,
        _ => return None,
    })
}

impl<'a> Unpickler<'a> {
    fn err(&self, at: usize, what: impl std::fmt::Display) -> String {
        format!("pickle byte {at}: {what}")
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                self.err(
                    self.pos,
                    format!(
                        "needs {n} bytes, {} left (the file is cut short)",
                        self.data.len() - self.pos
                    ),
                )
            })?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn le<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut b = [0u8; N];
        b.copy_from_slice(self.take(N)?);
        Ok(b)
    }

    /// A length read from the file, then that many bytes.
    fn sized(&mut self, len: u64) -> Result<&'a [u8], String> {
        let n = usize::try_from(len).map_err(|_| self.err(self.pos, "length too large"))?;
        self.take(n)
    }

    fn pop(&mut self, at: usize) -> Result<Value, String> {
        if self.marks.last().is_some_and(|&m| m >= self.stack.len()) {
            return Err(self.err(at, "pops past a mark"));
        }
        self.stack.pop().ok_or_else(|| self.err(at, "empty stack"))
    }

    fn pop_mark(&mut self, at: usize) -> Result<Vec<Value>, String> {
        let m = self
            .marks
            .pop()
            .ok_or_else(|| self.err(at, "no mark to pop to"))?;
        Ok(self.stack.split_off(m))
    }

    fn push_obj(&mut self, o: Obj) {
        self.objects.push(o);
        self.stack.push(Value::Obj(self.objects.len() - 1));
    }

    fn top_obj(&mut self, at: usize) -> Result<&mut Obj, String> {
        match self.stack.last() {
            Some(Value::Obj(i)) => Ok(&mut self.objects[*i]),
            Some(_) => Err(self.err(at, "expects a container on the stack")),
            None => Err(self.err(at, "empty stack")),
        }
    }

    fn str_of(&self, at: usize, b: &[u8]) -> Result<Rc<str>, String> {
        std::str::from_utf8(b)
            .map(Rc::from)
            .map_err(|_| self.err(at, "a string that is not UTF-8"))
    }

    fn run(&mut self) -> Result<Value, String> {
        loop {
            let at = self.pos;
            let op = self.u8()?;
            match op {
                0x80 => {
                    // PROTO
                    let p = self.u8()?;
                    if p > 5 {
                        return Err(self.err(at, format!("pickle protocol {p} is newer than 5")));
                    }
                }
                0x95 => {
                    // FRAME: a length hint only.
                    self.take(8)?;
                }
                b'.' => {
                    // STOP
                    let v = self.pop(at)?;
                    return Ok(v);
                }
                b'(' => self.marks.push(self.stack.len()),
                b'}' => self.push_obj(Obj::Dict(Vec::new())),
                b']' => self.push_obj(Obj::List(Vec::new())),
                b')' => self.push_obj(Obj::Tuple(Vec::new())),
                0x8f => self.push_obj(Obj::List(Vec::new())), // EMPTY_SET, read as a list
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'J' => {
                    let v = i32::from_le_bytes(self.le()?);
                    self.stack.push(Value::Int(v.into()));
                }
                b'K' => {
                    let v = self.u8()?;
                    self.stack.push(Value::Int(v.into()));
                }
                b'M' => {
                    let v = u16::from_le_bytes(self.le()?);
                    self.stack.push(Value::Int(v.into()));
                }
                0x8a | 0x8b => {
                    // LONG1, LONG4: little-endian two's complement.
                    let n = if op == 0x8a {
                        u64::from(self.u8()?)
                    } else {
                        u64::from(u32::from_le_bytes(self.le()?))
                    };
                    let b = self.sized(n)?;
                    self.stack.push(long_value(b));
                }
                b'G' => {
                    let v = f64::from_be_bytes(self.le()?);
                    self.stack.push(Value::Float(v));
                }
                b'X' | 0x8c | 0x8d => {
                    let n = match op {
                        b'X' => u64::from(u32::from_le_bytes(self.le()?)),
                        0x8c => u64::from(self.u8()?),
                        _ => u64::from_le_bytes(self.le()?),
                    };
                    let b = self.sized(n)?;
                    let s = self.str_of(at, b)?;
                    self.stack.push(Value::Str(s));
                }
                b'T' | b'U' => {
                    // BINSTRING, SHORT_BINSTRING (Python 2's str): read as text.
                    let n = if op == b'T' {
                        let n = i32::from_le_bytes(self.le()?);
                        u64::try_from(n).map_err(|_| self.err(at, "negative length"))?
                    } else {
                        u64::from(self.u8()?)
                    };
                    let b = self.sized(n)?;
                    self.stack
                        .push(Value::Str(Rc::from(String::from_utf8_lossy(b).as_ref())));
                }
                b'B' | b'C' | 0x8e => {
                    let n = match op {
                        b'B' => u64::from(u32::from_le_bytes(self.le()?)),
                        b'C' => u64::from(self.u8()?),
                        _ => u64::from_le_bytes(self.le()?),
                    };
                    let b = self.sized(n)?;
                    self.stack.push(Value::Bytes(Rc::from(b)));
                }
                b't' => {
                    let items = self.pop_mark(at)?;
                    self.push_obj(Obj::Tuple(items));
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop(at)?);
                    }
                    items.reverse();
                    self.push_obj(Obj::Tuple(items));
                }
                b'l' => {
                    let items = self.pop_mark(at)?;
                    self.push_obj(Obj::List(items));
                }
                0x91 => {
                    // FROZENSET, read as a list.
                    let items = self.pop_mark(at)?;
                    self.push_obj(Obj::List(items));
                }
                b'a' => {
                    let v = self.pop(at)?;
                    match self.top_obj(at)? {
                        Obj::List(l) => l.push(v),
                        _ => return Err(self.err(at, "APPEND to something not a list")),
                    }
                }
                b'e' | 0x90 => {
                    // APPENDS, ADDITEMS
                    let mut items = self.pop_mark(at)?;
                    match self.top_obj(at)? {
                        Obj::List(l) => l.append(&mut items),
                        _ => return Err(self.err(at, "APPENDS to something not a list")),
                    }
                }
                b'd' => {
                    let items = self.pop_mark(at)?;
                    let d = pairs(items).ok_or_else(|| self.err(at, "DICT of odd length"))?;
                    self.push_obj(Obj::Dict(d));
                }
                b's' => {
                    let v = self.pop(at)?;
                    let k = self.pop(at)?;
                    match self.top_obj(at)? {
                        Obj::Dict(d) => d.push((k, v)),
                        _ => return Err(self.err(at, "SETITEM on something not a dict")),
                    }
                }
                b'u' => {
                    let items = self.pop_mark(at)?;
                    let mut kv =
                        pairs(items).ok_or_else(|| self.err(at, "SETITEMS of odd length"))?;
                    match self.top_obj(at)? {
                        Obj::Dict(d) => d.append(&mut kv),
                        _ => return Err(self.err(at, "SETITEMS on something not a dict")),
                    }
                }
                b'q' | b'r' | 0x94 => {
                    let key = match op {
                        b'q' => u32::from(self.u8()?),
                        b'r' => u32::from_le_bytes(self.le()?),
                        _ => self.memo.len() as u32,
                    };
                    let v = self
                        .stack
                        .last()
                        .cloned()
                        .ok_or_else(|| self.err(at, "PUT on an empty stack"))?;
                    self.memo.insert(key, v);
                }
                b'h' | b'j' => {
                    let key = if op == b'h' {
                        u32::from(self.u8()?)
                    } else {
                        u32::from_le_bytes(self.le()?)
                    };
                    let v = self
                        .memo
                        .get(&key)
                        .cloned()
                        .ok_or_else(|| self.err(at, format!("GET of memo {key}, never put")))?;
                    self.stack.push(v);
                }
                b'c' => {
                    let module = self.line(at)?;
                    let name = self.line(at)?;
                    self.push_obj(Obj::Global { module, name });
                }
                0x93 => {
                    let name = self.pop(at)?;
                    let module = self.pop(at)?;
                    match (module, name) {
                        (Value::Str(m), Value::Str(n)) => self.push_obj(Obj::Global {
                            module: m.to_string(),
                            name: n.to_string(),
                        }),
                        _ => return Err(self.err(at, "STACK_GLOBAL of something not a name")),
                    }
                }
                b'R' => {
                    let args = self.pop(at)?;
                    let callable = self.pop(at)?;
                    let v = self.reduce(at, &callable, &args, 0)?;
                    self.stack.push(v);
                }
                0x81 => {
                    // NEWOBJ: cls.__new__(cls, *args), never called.
                    let _args = self.pop(at)?;
                    let cls = self.pop(at)?;
                    let name = self.callable_name(&cls);
                    self.push_obj(Obj::Opaque(name));
                }
                b'b' => {
                    // BUILD: `__setstate__` on what is below; the state of a dict
                    // (`OrderedDict._metadata`), a tensor or an opaque object is not needed.
                    self.pop(at)?;
                    if self.stack.is_empty() {
                        return Err(self.err(at, "BUILD on an empty stack"));
                    }
                }
                b'Q' => {
                    let pid = self.pop(at)?;
                    let s = self.storage(at, &pid)?;
                    self.push_obj(Obj::Storage(s));
                }
                b'I' | b'L' | b'S' | b'V' | b'F' | b'P' | b'p' | b'g' | b'0' | b'1' | b'2'
                | b'i' | b'o' | b'\x82' | b'\x83' | b'\x84' | b'\x92' | b'\x96' | b'\x97'
                | b'\x98' => {
                    return Err(self.err(
                        at,
                        format!(
                            "opcode {:?} (0x{op:02x}) is not one torch.save writes",
                            op as char
                        ),
                    ));
                }
                _ => {
                    return Err(self.err(at, format!("unknown opcode 0x{op:02x}")));
                }
            }
        }
    }

    /// A `GLOBAL` line: printable ASCII up to a newline, at most 256 bytes.
    fn line(&mut self, at: usize) -> Result<String, String> {
        let rest = &self.data[self.pos..];
        let n = rest
            .iter()
            .take(257)
            .position(|&b| b == b'\n')
            .ok_or_else(|| self.err(at, "GLOBAL without a newline within 256 bytes"))?;
        let s = &rest[..n];
        if !s.iter().all(|b| b.is_ascii_graphic()) {
            return Err(self.err(at, "GLOBAL name that is not printable ASCII"));
        }
        self.pos += n + 1;
        Ok(String::from_utf8_lossy(s).into_owned())
    }

    fn callable_name(&self, v: &Value) -> String {
        match v {
            Value::Obj(i) => match &self.objects[*i] {
                Obj::Global { module, name } => format!("{module}.{name}"),
                Obj::Opaque(n) => format!("({n})(...)"),
                _ => "a non-callable".into(),
            },
            _ => "a non-callable".into(),
        }
    }

    fn tuple(&self, v: &Value) -> Option<Vec<Value>> {
        match v {
            Value::Obj(i) => match &self.objects[*i] {
                Obj::Tuple(t) | Obj::List(t) => Some(t.clone()),
                _ => None,
            },
            _ => None,
        }
    }

    /// `callable(*args)` for the names a state dict needs; anything else is opaque.
    fn reduce(
        &mut self,
        at: usize,
        callable: &Value,
        args: &Value,
        depth: u8,
    ) -> Result<Value, String> {
        let (module, name) = match callable {
            Value::Obj(i) => match &self.objects[*i] {
                Obj::Global { module, name } => (module.clone(), name.clone()),
                _ => {
                    let n = self.callable_name(callable);
                    self.objects.push(Obj::Opaque(n));
                    return Ok(Value::Obj(self.objects.len() - 1));
                }
            },
            _ => return Err(self.err(at, "REDUCE of something not callable")),
        };
        let args = self
            .tuple(args)
            .ok_or_else(|| self.err(at, format!("REDUCE of {module}.{name} without a tuple")))?;
        let obj = match (module.as_str(), name.as_str()) {
            ("collections", "OrderedDict") => Obj::Dict(Vec::new()),
            ("torch._utils", "_rebuild_tensor_v2" | "_rebuild_tensor") => {
                Obj::Tensor(self.tensor(at, &args)?)
            }
            ("torch._utils", "_rebuild_parameter" | "_rebuild_parameter_with_state") => {
                return args
                    .into_iter()
                    .next()
                    .ok_or_else(|| self.err(at, "_rebuild_parameter without a tensor"));
            }
            // A tensor with Python attributes: (func, type, args, state).
            ("torch._tensor", "_rebuild_from_type_v2") if depth == 0 && args.len() >= 3 => {
                return self.reduce(at, &args[0], &args[2], 1);
            }
            _ => Obj::Opaque(format!("{module}.{name}")),
        };
        self.objects.push(obj);
        Ok(Value::Obj(self.objects.len() - 1))
    }

    fn usize_of(&self, at: usize, v: &Value, what: &str) -> Result<usize, String> {
        match v {
            Value::Int(i) => usize::try_from(*i).map_err(|_| self.err(at, format!("{what} {i}"))),
            _ => Err(self.err(at, format!("{what} is not an integer"))),
        }
    }

    fn usizes(&self, at: usize, v: &Value, what: &str) -> Result<Vec<usize>, String> {
        let t = self
            .tuple(v)
            .ok_or_else(|| self.err(at, format!("tensor {what} is not a tuple")))?;
        t.iter().map(|x| self.usize_of(at, x, what)).collect()
    }

    /// `_rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, hooks)`.
    fn tensor(&self, at: usize, args: &[Value]) -> Result<TensorRef, String> {
        if args.len() < 4 {
            return Err(self.err(at, "a tensor rebuilt from fewer than 4 arguments"));
        }
        let storage = match self.objects_of(&args[0]) {
            Some(Obj::Storage(s)) => s.clone(),
            _ => return Err(self.err(at, "a tensor whose storage is not a persistent id")),
        };
        let offset = self.usize_of(at, &args[1], "storage offset")?;
        let shape = self.usizes(at, &args[2], "size")?;
        let stride = self.usizes(at, &args[3], "stride")?;
        if shape.len() != stride.len() {
            return Err(self.err(at, "a tensor whose size and stride differ in length"));
        }
        Ok(TensorRef {
            storage,
            offset,
            shape,
            stride,
        })
    }

    fn objects_of(&self, v: &Value) -> Option<&Obj> {
        match v {
            Value::Obj(i) => self.objects.get(*i),
            _ => None,
        }
    }

    /// A persistent id: `('storage', torch.FloatStorage, key, location, numel, ...)`.
    fn storage(&self, at: usize, pid: &Value) -> Result<StorageRef, String> {
        let t = self
            .tuple(pid)
            .ok_or_else(|| self.err(at, "a persistent id that is not a tuple"))?;
        if t.len() < 5 || t[0] != Value::Str(Rc::from("storage")) {
            return Err(self.err(at, "a persistent id that is not a torch storage"));
        }
        let dtype = match self.objects_of(&t[1]) {
            Some(Obj::Global { module, name }) => storage_dtype(module, name)
                .ok_or_else(|| self.err(at, format!("storage type {module}.{name} is not read")))?,
            _ => return Err(self.err(at, "a storage type that is not a name")),
        };
        let key = match &t[2] {
            Value::Str(s) => s.to_string(),
            Value::Int(i) => i.to_string(),
            _ => return Err(self.err(at, "a storage key that is not a string")),
        };
        let numel = self.usize_of(at, &t[4], "storage size")?;
        if t.get(5).is_some_and(|v| *v != Value::None) {
            return Err(self.err(
                at,
                "a storage view (torch < 0.4): load and save it with a newer torch",
            ));
        }
        Ok(StorageRef { key, dtype, numel })
    }
}

fn pairs(items: Vec<Value>) -> Option<Vec<(Value, Value)>> {
    if !items.len().is_multiple_of(2) {
        return None;
    }
    let mut out = Vec::with_capacity(items.len() / 2);
    let mut it = items.into_iter();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        out.push((k, v));
    }
    Some(out)
}

fn long_value(b: &[u8]) -> Value {
    if b.len() <= 8 {
        let fill = if b.last().is_some_and(|&x| x & 0x80 != 0) {
            0xff
        } else {
            0
        };
        let mut buf = [fill; 8];
        buf[..b.len()].copy_from_slice(b);
        Value::Int(i64::from_le_bytes(buf))
    } else {
        Value::BigInt(Rc::from(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root_obj(p: &Pickle) -> &Obj {
        p.obj(&p.root).unwrap()
    }

    #[test]
    fn reads_a_protocol_2_dict_of_numbers_and_strings() {
        // pickle.dumps({'a': 1, 'b': [2.5, 'x'], 'c': None, 'd': -3, 'e': 300}, protocol=2)
        let data = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01K\x01X\x01\x00\x00\x00bq\x02]q\x03(G@\x04\x00\x00\x00\x00\x00\x00X\x01\x00\x00\x00xq\x04eX\x01\x00\x00\x00cq\x05NX\x01\x00\x00\x00dq\x06J\xfd\xff\xff\xffX\x01\x00\x00\x00eq\x07M,\x01u.";
        let p = read(data, 0).unwrap();
        assert_eq!(p.end, data.len());
        let Obj::Dict(d) = root_obj(&p) else {
            panic!("not a dict")
        };
        assert_eq!(d.len(), 5);
        assert_eq!(d[0], (Value::Str("a".into()), Value::Int(1)));
        let Some(Obj::List(l)) = p.obj(&d[1].1) else {
            panic!("not a list")
        };
        assert_eq!(l, &vec![Value::Float(2.5), Value::Str("x".into())]);
        assert_eq!(d[2].1, Value::None);
        assert_eq!(d[3].1, Value::Int(-3));
        assert_eq!(d[4].1, Value::Int(300));
    }

    #[test]
    fn a_call_of_any_other_global_is_never_made_only_named() {
        // pickle.dumps(os.system('echo pwned')) as protocol 0's GLOBAL + REDUCE.
        let data = b"\x80\x02cposix\nsystem\nq\x00X\n\x00\x00\x00echo pwnedq\x01\x85q\x02Rq\x03.";
        let p = read(data, 0).unwrap();
        assert_eq!(root_obj(&p), &Obj::Opaque("posix.system".into()));
    }

    #[test]
    fn refuses_text_opcodes_unknown_opcodes_and_cut_files() {
        let e = read(b"I1\n.", 0).err().unwrap();
        assert!(
            e.contains("byte 0") && e.contains("not one torch.save writes"),
            "{e}"
        );
        let e = read(b"\x80\x02\xff", 0).err().unwrap();
        assert!(e.contains("unknown opcode 0xff"), "{e}");
        let e = read(b"\x80\x02X\xff\xff\xff\x7f", 0).err().unwrap();
        assert!(e.contains("cut short"), "{e}");
        let e = read(b"\x80\x02}", 0).err().unwrap();
        assert!(e.contains("cut short"), "{e}");
        let e = read(b"\x80\x02h\x05.", 0).err().unwrap();
        assert!(e.contains("never put"), "{e}");
        let e = read(b"\x80\x02(.", 0).err().unwrap();
        assert!(e.contains("past a mark"), "{e}");
    }

    #[test]
    fn a_list_that_holds_itself_is_a_cycle_of_indices() {
        // l = []; l.append(l); pickle.dumps(l, protocol=2)
        let data = b"\x80\x02]q\x00h\x00a.";
        let p = read(data, 0).unwrap();
        assert_eq!(root_obj(&p), &Obj::List(vec![Value::Obj(0)]));
    }

    #[test]
    fn long1_integers_keep_their_sign_and_width() {
        assert_eq!(long_value(&[0xff]), Value::Int(-1));
        assert_eq!(long_value(&[0x00, 0x80, 0x00]), Value::Int(0x8000));
        assert!(matches!(long_value(&[1; 10]), Value::BigInt(_)));
    }

    proptest::proptest! {
        #[test]
        fn never_panics_on_any_bytes(data in proptest::collection::vec(proptest::num::u8::ANY, 0..200)) {
            let _ = read(&data, 0);
        }
    }
}
