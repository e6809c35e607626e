//! A running custom law: one wasmtime store and instance of a checked module, stepped
//! once per tick through its I/O block under a refilled fuel budget, without allocating.

use ckcm_control::external::MAX_PARAMS;
use ckcm_control::{
    ExternalInput, ExternalLaw, ExternalOutput, LawFault, LawFaultKind, MAX_JOINTS,
};
use wasmtime::{InstancePre, Memory, Store, Trap, TypedFunc};

use crate::abi::{FLAG_H_HAT, FLAG_S, IoOffsets};
use crate::limits::{INIT_FUEL, Limits};
use crate::module::LawModule;

/// An instantiated module: its store, memory and the functions the host calls.
pub(crate) struct Live {
    store: Store<Limits>,
    instance: wasmtime::Instance,
    memory: Memory,
}

impl Live {
    /// A new store and instance, with `fuel` for the start function and what follows.
    pub(crate) fn instantiate(pre: &InstancePre<Limits>, fuel: u64) -> Result<Live, LawFault> {
        let mut store = Store::new(pre.module().engine(), Limits::default());
        store.limiter(|limits| limits);
        store
            .set_fuel(fuel)
            .map_err(|e| LawFault::new(LawFaultKind::Trap, format!("{e:#}")))?;
        let instance = pre
            .instantiate(&mut store)
            .map_err(|e| classify(e, store.data_mut(), fuel, "instantiation"))?;
        let memory = instance
            .get_memory(&mut store, "memory")
            .ok_or_else(|| LawFault::new(LawFaultKind::Trap, "no exported memory"))?;
        Ok(Live {
            store,
            instance,
            memory,
        })
    }

    /// Calls the export `name`, of type `() -> i32`, under the fuel left.
    pub(crate) fn call_i32(&mut self, name: &str) -> Result<i32, String> {
        let func = self
            .instance
            .get_typed_func::<(), i32>(&mut self.store, name)
            .map_err(|e| format!("{name}: {e:#}"))?;
        func.call(&mut self.store, ())
            .map_err(|e| format!("{name}: {}", classify(e, self.store.data_mut(), 0, name)))
    }

    /// The memory's size now, bytes.
    pub(crate) fn memory_size(&self) -> usize {
        self.memory.data_size(&self.store)
    }

    /// The memory's bytes.
    pub(crate) fn memory_bytes(&self) -> &[u8] {
        self.memory.data(&self.store)
    }
}

/// A failure of a call into the module, as a fault: a denied memory or table grab, the
/// fuel run out, or any other trap.
fn classify(error: wasmtime::Error, limits: &mut Limits, fuel: u64, what: &str) -> LawFault {
    if let Some(bytes) = limits.memory_denied.take() {
        return LawFault::new(
            LawFaultKind::MemoryLimit,
            format!(
                "{what}: memory of {bytes} bytes asked, the cap is {} bytes",
                crate::MAX_MEMORY_BYTES
            ),
        );
    }
    if let Some(elements) = limits.table_denied.take() {
        return LawFault::new(
            LawFaultKind::MemoryLimit,
            format!(
                "{what}: table of {elements} elements asked, the cap is {}",
                crate::MAX_TABLE_ELEMENTS
            ),
        );
    }
    match error.downcast_ref::<Trap>() {
        Some(Trap::OutOfFuel) => LawFault::new(
            LawFaultKind::BudgetExceeded,
            format!("{what}: used all of its {fuel} fuel"),
        ),
        Some(trap) => LawFault::new(LawFaultKind::Trap, format!("{what}: {trap}")),
        None => LawFault::new(LawFaultKind::Trap, format!("{what}: {error:#}")),
    }
}

/// A live instance ready to step: `ckcm_step` resolved, the I/O block's address known.
struct Running {
    live: Live,
    step: TypedFunc<(), i32>,
}

/// A custom law running in its sandbox, the [`ExternalLaw`] a controller steps.
pub struct WasmLaw {
    module: LawModule,
    params: [f64; MAX_PARAMS],
    n: usize,
    period_s: f64,
    fuel_per_tick: u64,
    mbar: Option<f64>,
    /// The instance, or why the last (re)instantiation failed (a fault at the next step).
    running: Result<Running, LawFault>,
}

impl WasmLaw {
    /// Instantiates `module` with these parameter values (declared order), calling
    /// `ckcm_init(n, period_s)`.
    pub(crate) fn new(
        module: LawModule,
        params: [f64; MAX_PARAMS],
        n: usize,
        period_s: f64,
        fuel_per_tick: u64,
        mbar: Option<f64>,
    ) -> Result<WasmLaw, LawFault> {
        let running = start(&module, &params, n, period_s)?;
        Ok(WasmLaw {
            module,
            params,
            n,
            period_s,
            fuel_per_tick,
            mbar,
            running: Ok(running),
        })
    }

    /// The module this law runs.
    pub fn module(&self) -> &LawModule {
        &self.module
    }

    /// The fuel the last step used (its budget minus what was left), for measuring what
    /// a module needs.
    pub fn fuel_used_last_step(&self) -> Option<u64> {
        let running = self.running.as_ref().ok()?;
        let left = running.live.store.get_fuel().ok()?;
        Some(self.fuel_per_tick.saturating_sub(left))
    }
}

/// A fresh instance: params written, `ckcm_init` called under [`INIT_FUEL`].
fn start(
    module: &LawModule,
    params: &[f64; MAX_PARAMS],
    n: usize,
    period_s: f64,
) -> Result<Running, LawFault> {
    let mut live = Live::instantiate(module.pre(), INIT_FUEL)?;
    let io = module.io();
    {
        let data = live.memory.data_mut(&mut live.store);
        for (k, value) in params.iter().enumerate() {
            put(data, io + IoOffsets::PARAMS + 8 * k, *value);
        }
    }
    let init = live
        .instance
        .get_typed_func::<(i32, f64), i32>(&mut live.store, "ckcm_init")
        .map_err(|e| LawFault::new(LawFaultKind::Trap, format!("ckcm_init: {e:#}")))?;
    let code = init
        .call(&mut live.store, (n as i32, period_s))
        .map_err(|e| classify(e, live.store.data_mut(), INIT_FUEL, "ckcm_init"))?;
    if code != 0 {
        return Err(LawFault::new(
            LawFaultKind::Trap,
            format!("ckcm_init returned {code}"),
        ));
    }
    let step = live
        .instance
        .get_typed_func::<(), i32>(&mut live.store, "ckcm_step")
        .map_err(|e| LawFault::new(LawFaultKind::Trap, format!("ckcm_step: {e:#}")))?;
    Ok(Running { live, step })
}

#[inline]
fn put(data: &mut [u8], at: usize, value: f64) {
    data[at..at + 8].copy_from_slice(&value.to_le_bytes());
}

#[inline]
fn get(data: &[u8], at: usize) -> f64 {
    let mut bytes = [0u8; 8];
    bytes.copy_from_slice(&data[at..at + 8]);
    f64::from_le_bytes(bytes)
}

#[inline]
fn put_joints(data: &mut [u8], at: usize, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        put(data, at + 8 * i, *v);
    }
}

#[inline]
fn get_joints(data: &[u8], at: usize, n: usize) -> [f64; MAX_JOINTS] {
    let mut out = [0.0; MAX_JOINTS];
    for (i, v) in out.iter_mut().enumerate().take(n) {
        *v = get(data, at + 8 * i);
    }
    out
}

impl ExternalLaw for WasmLaw {
    fn step(&mut self, input: &ExternalInput<'_>) -> Result<ExternalOutput, LawFault> {
        let running = match &mut self.running {
            Ok(running) => running,
            Err(fault) => return Err(fault.clone()),
        };
        let n = self.n;
        let io = self.module.io();
        let live = &mut running.live;
        // Cannot fail with fuel enabled in the engine's config.
        let _ = live.store.set_fuel(self.fuel_per_tick);
        {
            let data = live.memory.data_mut(&mut live.store);
            put(data, io + IoOffsets::T_S, input.t_s);
            put(data, io + IoOffsets::INTERVAL_S, input.interval_s);
            put_joints(data, io + IoOffsets::Q, &input.q[..n]);
            put_joints(data, io + IoOffsets::Q_DOT, &input.q_dot[..n]);
            put_joints(data, io + IoOffsets::Q_D, &input.q_d[..n]);
            put_joints(data, io + IoOffsets::Q_DOT_D, &input.q_dot_d[..n]);
            put_joints(data, io + IoOffsets::Q_DDOT_D, &input.q_ddot_d[..n]);
            put_joints(data, io + IoOffsets::TAU_PREV, &input.tau_prev[..n]);
            for i in 0..n {
                put(data, io + IoOffsets::FORCE + 8 * i, f64::NAN);
            }
            data[io + IoOffsets::FLAGS..io + IoOffsets::FLAGS + 4].copy_from_slice(&[0; 4]);
        }
        let code = running
            .step
            .call(&mut live.store, ())
            .map_err(|e| classify(e, live.store.data_mut(), self.fuel_per_tick, "ckcm_step"))?;
        if code != 0 {
            return Err(LawFault::new(
                LawFaultKind::Trap,
                format!("ckcm_step returned {code}"),
            ));
        }
        let data = live.memory.data(&live.store);
        let mut flags = [0u8; 4];
        flags.copy_from_slice(&data[io + IoOffsets::FLAGS..io + IoOffsets::FLAGS + 4]);
        let flags = u32::from_le_bytes(flags);
        Ok(ExternalOutput {
            n,
            force: get_joints(data, io + IoOffsets::FORCE, n),
            s: (flags & FLAG_S != 0).then(|| get_joints(data, io + IoOffsets::S, n)),
            h_hat: (flags & FLAG_H_HAT != 0).then(|| get_joints(data, io + IoOffsets::H_HAT, n)),
        })
    }

    fn reset(&mut self) {
        self.running = start(&self.module, &self.params, self.n, self.period_s);
    }

    fn fresh(&self) -> Result<Box<dyn ExternalLaw>, LawFault> {
        WasmLaw::new(
            self.module.clone(),
            self.params,
            self.n,
            self.period_s,
            self.fuel_per_tick,
            self.mbar,
        )
        .map(|law| Box::new(law) as Box<dyn ExternalLaw>)
    }

    fn mbar(&self) -> Option<f64> {
        self.mbar
    }
}
