//! Exponential integrator for the lumped planetary model, exact per contact state.
//!
//! The model (see [`crate::simulate`]) is linear in the state between contact changes except for
//! the within-segment variation of the mesh stiffnesses, the transmission error and, under
//! variable speed, the gyroscopic and centripetal terms. In the mass-normalised elastic modal
//! coordinates η of the mean-stiffness system (q = Φ η; the rigid-body mode, which
//! `simulate` projects out, is simply absent) it reads
//!
//! ```text
//! η̈ + (D + Ω_r Ĝ) η̇ + (Λ + Σ_j (k̂_j − k̄_j) w_j w_jᵀ − Ω_r² K̂_Ω) η = f(t, η, η̇)
//! f = ĝ T(t) + Σ_j w_j u_j − (Ω − Ω_r) Ĝ η̇ + (Ω² − Ω_r²) K̂_Ω η
//! u_j = −(k_j(t) − k̂_j) w_jᵀη + k_j(t) e_j(t)
//! ```
//!
//! with Λ = diag(ω_i²), D = diag(2ζω_i), w_j = Φᵀ v_j the mesh vectors, Ĝ = ΦᵀGΦ,
//! K̂_Ω = ΦᵀK_ΩΦ, ĝ = Φᵀ(load per N·m), k̄_j the mean stiffness of the modal basis, k̂_j the
//! **frozen stiffness** of mesh j in the current contact state (a constant per contact class,
//! see [`ContactSystem::select_contact`]) and Ω_r a fixed reference carrier speed.
//!
//! **Per contact state** (the set of smooth stiffness pieces of all meshes) the left-hand side
//! is a constant linear system y' = A y, y = (η, η̇). A is diagonalised once,
//! A = V diag(λ) V⁻¹ (all modes are under-damped, so λ come in conjugate pairs and the state is
//! y = 2 Re(V₊ z) with one complex coordinate z_i per pair), and propagated exactly. The input
//! f is taken linear in time over each step (exponential time differencing of order 2,
//! Cox & Matthews 2002; Hochbruck & Ostermann, "Exponential integrators", Acta Numerica 19
//! (2010) 209–286, Sec. 2.2):
//!
//! ```text
//! z(t + τ) = e^{τλ} z + τ φ₁(τλ) g(t) + τ φ₂(τλ) (g(t + τ) − g(t)),   g = L₊ [0; f]
//! φ₁(x) = (eˣ − 1)/x,  φ₂(x) = (eˣ − 1 − x)/x²,  φ₃(x) = (eˣ − 1 − x − x²/2)/x³
//! ```
//!
//! The mesh part of g(t + τ) depends on the new state through the mesh deflections: it is
//! solved implicitly, an nm × nm linear system in the nm mesh deflections δ_j = w_jᵀη
//! (nm = 2N meshes). The speed terms are small (Ω h ≈ 10⁻⁴) and taken explicitly: evaluated
//! from z every [`SPEED_STRIDE`] = 4 lattice points (30 kHz at the 1/120 000 s step) and at every
//! contact change, and linearly extrapolated from the last two evaluations in between. G and
//! K_Ω act only on the 2(N + 3) translational DOFs of the members, so the terms go through
//! those: their displacements and velocities from z, the physical speed forces on them, and
//! their input L₊,η̇ Φᵀ f (`Contact::sp`; since 0.15, −30 % of the products of the modal
//! form Ĝ η̇, K̂_Ω η, −2.3 % of the instructions of a +200 rpm ramp on the dataset path:
//! 7.832e8 → 7.649e8 with `sim_profile 2 … band ramp` minus `1 …`). Their
//! share of the response is of order 2(Ω − Ω_r)/ω ≈ 10⁻³ for a 1 kHz mode. Sampling them at
//! half the step rate (gearsynth 0.11 to 0.13) changed the accuracy contract's ramp and
//! fluctuation cases by ≤ 1e-5 (+200 rpm ramp waveform 3.42e-4 → 3.43e-4, ±50 rpm fluctuation
//! lines 9.32e-4 → 9.43e-4) for 11.5 % fewer instructions on a ramp (callgrind,
//! `sim_profile 1 exponential band ramp`: 1.888e9 → 1.671e9); every 4 lattice points (since
//! 0.14) moves them to 4.38e-4 and 1.33e-3, a tenth of the contract's limits (5e-3, 1e-2), for
//! another 6 % there and 3.0 % of benchmark-v1 (`generate` with `runs = 4`, one thread:
//! 2.7454e10 → 2.6637e10 instructions). Every 8 lattice points (15 kHz, measured 2026-12-25, not
//! taken) quadruples them: +200 rpm ramp 2.93e-3 / 6.41e-3, ±50 rpm 3.37e-3 / 7.97e-3, the
//! terms' own high-mode content (up to 21 kHz) then sampled below its rate.
//!
//! The mesh impulses J_j = ∫ k_j (w_jᵀη − e_j) dt are integrated with the same exactness, and
//! on the band-limited path also the integrals whose derivatives `antialias` turns into the
//! band-limited outputs, Q_d = ∫ (q_d − q_d(t₀)) dt of the DOFs read and
//! K_j = ∫ (J_j − F_ref,j t) dt of the meshes read. They are linear in ∫z and ∬z over the
//! contact state, which follow from z itself: integrating ż = λz + g from the state's entry
//! t_s, where z = z_s,
//!
//! ```text
//! S₁ = ∫_{t_s}^t z = (z − z_s − G₁)/λ,    S₂ = ∬ z = (S₁ − (t − t_s) z_s − G₂)/λ
//! G₁ = ∫_{t_s}^t g,  G₂ = ∬ g
//! ```
//!
//! (every elastic mode has |λ| ≥ ω_i > 0). G₁ and G₂ are the integrals of the step's input
//! polynomial, which real quadrature weights give exactly (those of ∫u and ∬u, `StepCoef`), so
//! each step adds to two modal sums (and the same quadratures of u to two per-mesh sums), and
//! J, Q and K are projected from S₁, S₂ where they are read, at grid points and contact changes
//! (`ExpIntegrator::integrals_at`). Until gearsynth 0.13 each step integrated z itself,
//! ∫z = τ φ₁ z + τ² φ₂ g(t) + τ² φ₃ (g(t + τ) − g(t)) and ∬z through φ₄, φ₅: 8 of its 12
//! complex products a mode, and eight weight vectors per step length. The two forms are the
//! same integral to rounding: the accuracy contract's numbers agree to three digits and the
//! quickstart's float32 vibration in its last bit (13 % of the samples). Projecting from the
//! sums instead of 8 + 8 + (DOFs read) dot products every step was −4.8 % instructions at
//! constant speed in 0.10.0 (callgrind, 1.424e9 → 1.355e9).
//!
//! Steps are fixed: p equal steps of at most [`MAX_STEP_S`] per two output spacings, on a
//! lattice anchored at the first grid point. On the 80 kHz grid of a 20 kHz output p = 3, so
//! every second grid point lies in the middle of a step; it is reported from the step's dense
//! output (`MidCoef`: the same input polynomial evaluated at τ/2), which costs a few vector
//! updates instead of a step of its own. A contact change (a breakpoint of the system) splits
//! a step, and a split step that contains a grid position t_first + i·dt ends there too (for
//! every integer i, also before and after the grid, so that the steps of a period do not
//! depend on where the record starts: the periodic form of [`crate::periodic`] compares one
//! period with the next to 1e-10). After a contact change the modal coordinates are rotated
//! into the new state's basis, z ← L₊,new · 2 Re(V₊,old z). Contact states recur (the healthy
//! mesh cycle has 8 for the paper's gearbox), so each is diagonalised once per run and cached;
//! the frozen stiffness of a mesh depends on the class of its piece (number of tooth pairs in
//! contact), and a cracked tooth in contact, more than 1 % off its class, is a class of its own
//! ([`crate::simulate::frozen_classes`]).
//!
//! There is no error estimate: accuracy is checked against DOPRI5 at rtol 1e-9 in
//! `tests/accuracy_contract.rs`. Per step the method does not allocate (contact states are
//! built, and allocate, only when first met).
//!
//! **Accuracy (nine cases of the accuracy contract, worst channel).** With the quadratic input
//! form (`StepCoef`) the method meets the contract at [`MAX_STEP_S`] = 1/120 000 s (default
//! since gearsynth 0.12, measured 2026-12-24): waveform ≤ 1.6e-3, mesh lines ≤ 6.4e-3 (N = 5;
//! healthy 6.6e-4 / 2.7e-3; ending a step at each midpoint grid point instead of the dense
//! output, 25 % more steps, gave 1.6e-3 / 6.2e-3, healthy 5.2e-4 / 1.5e-3). At 1/160 000 s (0.5 to 0.11, measured 2026-12-17): waveform
//! ≤ 7.9e-4, mesh lines ≤ 3.8e-3 (N = 5; healthy 3.3e-4 / 1.3e-3, against 5.5e-4 / 2.3e-3 with
//! the linear form). At 1/80 000 s it does not (sun Crack2 H lines 1.9e-2, N = 5 1.3e-2,
//! healthy 7.4e-3). The error goes as τ² here (1/40 000 s, one step per two grid spacings:
//! healthy 7.5e-3 / 3.2e-2, sun Crack2 H 2.4e-2 / 0.15, N = 5 1.4e-2 / 3.8e-2; measured
//! 2026-12-24).
//!
//! **What limits the step** (measured 2026-12-24 by switching parts of the model off in both
//! integrators, the DOPRI5 reference included; healthy case at 1/40 000 s, waveform / lines):
//! - full model: 7.5e-3 / 3.2e-2;
//! - stiffness constant on each smooth piece (k_j = k̂_j, so the model is linear between
//!   contact changes) and no transmission error: 2.4e-6 / 1.9e-5. The contact changes, the
//!   rotation between states and the outputs cost next to nothing;
//! - the within-piece stiffness variation alone (no transmission error): 7.0e-3 / 2.2e-2.
//!   Freezing k̂ on 4 or 16 equal sub-pieces of every piece lowers it to 2.8e-3 / 7.4e-3 and
//!   9.3e-4 / 1.5e-3;
//! - the transmission error alone (stiffness constant on each piece): 3.7e-3 / 1.4e-2, of
//!   which the dependence of its phase on h_vib is most of the line error (2.7e-3 / 4.5e-3
//!   without it). Through e_j(h_nom + h_vib) the input carries k_j e_j′ h_vib(t), which rings
//!   with the high modes as (k_j − k̂_j) δ_j does. Evaluating e_j at the corrected instead of
//!   the predicted end state (one more mesh solve per step) recovers little: the sun rotation's
//!   point-sample error 2.1e-3 → 2.0e-3, against 4.4e-4 without the dependence.
//!
//! Both state-dependent products are taken as a polynomial input over the step, and the high
//! modes in δ_j and h_vib are what a polynomial cannot follow at longer steps. At 1/80 000 s
//! the model without the h_vib dependence and with k̂ frozen on 4 sub-pieces meets the
//! contract in all nine cases (worst waveform 1.7e-3, N = 5; worst lines 5.3e-3, sun Crack2 H),
//! while each change alone does not (without the h_vib dependence: sun Crack2 H lines 2.0e-2,
//! N = 5 1.2e-2; sub-pieces alone: N = 5 1.3e-2), nor does the quadratic form in the steps
//! after a split step with the history at its unequal spacing (N = 5 lines 1.3e-2). A method
//! that puts both products into the propagator could therefore take 1.5× longer steps; the
//! h_vib dependence is physics (the transmission error follows the gear's actual angle) and
//! stays in the model.
//!
//! Sub-pieces are contact changes and contact states of their own, and cost accordingly
//! (callgrind, `sim_profile 2 exponential band constant` minus `1 …`, one simulated second with
//! the states built, on a build with the experiment's switches): 1/120 000 s 1.083e9
//! instructions, 1/80 000 s 7.92e8 (−27 %), with 2 sub-pieces 8.63e8 (−20 %), with 4 1.127e9
//! (+4 %). With 2 sub-pieces and without the h_vib dependence, 1/80 000 s misses the contract
//! only on the sun Crack2 H lines (1.09e-2), so more sub-pieces on the cracked tooth's own
//! pieces alone might do.
//!
//! **Longer steps, tried on 2026-12-25 and not shipped** (a build with switches for each
//! variant; worst mesh-line error over the channels of the accuracy contract at 1/80 000 s for
//! healthy / sun Crack2 H / N = 5, every waveform error ≤ 4.6e-3):
//!
//! | variant at 1/80 000 s | healthy | sun Crack2 H | N = 5 | cases over 1 % |
//! |---|---|---|---|---|
//! | quadratic input (as shipped) | 7.3e-3 | 1.93e-2 | 1.37e-2 | 2 |
//! | each mode's diagonal self-term κ_i = −½ Σ_j B_m,ij Δk_j C_z,ji in its exponent, φ's per step | 8.0e-3 | 1.45e-2 | 1.67e-2 | 2 |
//! | the same with the h_vib term, or with κ extrapolated to the middle of the step | 7.9–8.0e-3 | 1.45–1.46e-2 | 1.62–1.67e-2 | 2 |
//! | the linear-form steps (first after a contact change, split steps) as 4 sub-steps | 6.7e-3 | 1.93e-2 | 1.30e-2 | 2 |
//! | h_vib at the corrected end state (a second mesh solve per step) | 3.6e-3 | 1.94e-2 | 1.19e-2 | 2 |
//! | cubic input (history g(t − 2τ) too) | 6.1e-3 | 1.14e-2 | 1.18e-2 | 2 |
//! | quartic input (g(t − 3τ) too) | 2.7e-3 | 1.16e-2 | 1.06e-2 | 2 |
//! | quartic input and the second mesh solve | 2.7e-3 | 1.15e-2 | 4.5e-3 | 1 (sun Crack2 H) |
//! | quartic input, k and e again at the corrected h_vib with δ kept (no second solve) | 2.8e-3 | 1.15e-2 | 4.6e-3 | 1 (sun Crack2 H) |
//!
//! So the resonant self-interaction of the high modes is not what limits the step (the
//! self-term moved the waveform errors by −20 to −35 % and the lines either way), nor are
//! the low-order steps at contact changes (10 % of the steps at 1/80 000 s). A higher-order
//! input helps the healthy cases (the error at their worst line, a weak harmonic at 5–8 kHz,
//! goes down with the order), but the sun Crack2 H lines stay at 1.15e-2 whatever the order:
//! with the quartic input and the second solve they are 1.15e-2, 6.8e-3 and 1.1e-3 at
//! 1/80 000, 1/120 000 and 1/160 000 s, and move either way with changes that improve every
//! other case (sub-stepping the contact-change steps as well: 1.86e-2). That worst line is
//! hardly a line: at 1/80 000 s it is acc sun.y at 18 f_m = 6 300 Hz, whose bin (3.3e-3 in
//! the channel's units) lies between two crack sidebands 17 and 19 times stronger (6 290 and
//! 6 310 Hz; sidebands every ≈ 24 Hz). The contract's peak over three bins picks the 6 305 Hz
//! bin on the flank of the 6 310 Hz sideband, off by +1.15 %, while the six sideband peaks
//! from 6 240 to 6 360 Hz are within +0.3 to +0.8 %. So in the cracked cases the line
//! criterion partly measures sideband flanks, where a tiny shift in frequency or phase reads
//! as a large relative error. Counting a harmonic only where the reference spectrum has a
//! local peak in its three bins (a change of the contract, not made): sun Crack2 H lines
//! 2.9e-3 at 1/120 000 s (5.1e-3 now) and 7.7e-3 at 1/80 000 s with the quadratic input, which
//! then fails on N = 5 alone (1.37e-2), as does the quartic input (1.06e-2); the quartic input
//! with k, e at the corrected h_vib meets it in all nine cases (worst lines 5.5e-3, planet-1
//! Crack2 H; waveforms ≤ 3.4e-3). The mesh tables are not the cause either: their cubic pieces
//! meet at the cell boundaries to 1.6e-9 of the mean stiffness.
//!
//! Even if 1/80 000 s met the contract it would save less than its step count suggests
//! (callgrind, `sim_profile 2 … band constant` minus `1 …`, same build): 7.95e8 instructions
//! at 1/120 000 s, 5.78e8 at 1/80 000 s with the quadratic input (−27 %: a third fewer steps
//! and no midpoint output, while the 80 kHz grid's outputs and integrals stay); with the
//! quartic input 6.22e8 (−22 %; ≈ 550 instructions a step more than the quadratic form), with
//! it and k, e at the corrected h_vib 7.42e8 (−7 %; the second evaluation of the mesh state
//! and of B_m u costs ≈ 1 500 instructions a step as built), with it and the second solve
//! 8.82e8 (+11 %, measured before the quartic terms were tuned). So the one variant that
//! meets the contract but for the sideband flank would save ≈ 7 % of the dataset path, ≈ 5 %
//! of benchmark-v1; the quartic input alone, which misses N = 5 too, ≈ 17 % of benchmark-v1,
//! about half of what its goal needs.
//!
//! The grid and its fold at a housing accelerometer do not depend on the step (0.23 % of its
//! RMS at R = 4 with either step, `examples/fold_at_sensor.rs`); a 60 kHz grid (R = 3, two
//! steps of 1/120 000 s per point) would save ≈ 10 % more but fold 0.57 %, and was not taken.
//!
//! **Cost** (`valgrind --tool=callgrind`, deterministic, unlike wall time on the shared machine;
//! `examples/sim_profile.rs`, one simulated second of chen2013 on the dataset path, i.e. the
//! band-limited series the default housing sensors read): 1.34e9 instructions at constant
//! speed and 1.59e9 on a +200 rpm ramp with gearsynth 0.11.0 (the speed terms every second
//! lattice point and the integrals from modal sums, above: −5.9 % and −15.7 % from 0.10.0's
//! 1.42e9 and 1.89e9; 1.44e9 and 1.90e9 with 0.9.0,
//! which still stored the mesh impulses; 0.9.0 made the outputs derivatives of the integrals
//! Q and K: the double integral ∬z, one more dot per mesh and one per DOF read each step,
//! +18 % and +13 % over 0.8.0's 1.22e9 and 1.69e9, same session), against
//! 2.11e9 and 2.14e9 for DOPRI5 at its default rtol before 0.9.0 (gearsynth 0.4.0's form of
//! this integrator: 2.27e9 at constant speed). What made it cheaper, in order of effect:
//! - only the outputs the caller reads ([`Integrator::select_outputs`],
//!   [`Integrator::select_integrals`]): on the band-limited path the integrals Q of the DOFs
//!   the sensors derive series from, the displacements of the sun and carrier rotations only,
//!   no velocities; and (since 2026-12-24, after 0.13.0) J and K of only the meshes whose
//!   force is read, the N ring-planet meshes of the housing sensors instead of all 2N (N dot
//!   products fewer at every point of the 80 kHz grid and 2N at every contact change:
//!   `sim_profile 2 … band constant` minus `1 …` 8.717e8 → 8.321e8 instructions, −4.5 %;
//!   benchmark-v1 with 4 runs 3.179e10 → 3.069e10, −3.5 %; same bits);
//! - the step compiled for the model's size (3 to 6 planets, so every loop count is a
//!   constant), split complex storage (`split`) and AVX2 kernels for its dot products and
//!   updates (`Kernels`; same summation order as the portable code, so the same bits:
//!   `tests/exponential_integrator.rs`);
//! - the speed terms' input extrapolated in input space, and r(t + τ) from per-state rows
//!   acting on z (`Contact` `rg`, `rk`) instead of rebuilding (η, η̇) every step;
//! - φ-functions by a backward recurrence, the mesh system without pivoting (`solve_dense`;
//!   since 0.13 by its Neumann series, `solve_neumann`, below),
//!   eigenvectors by inverse iteration on the m × m quadratic pencil (≈ 9.5 M instructions per
//!   contact state instead of 18.7 M; ≈ 7.9 M since the eigenvector residual is taken on the
//!   pencil and the conditioning of V checked on a probe vector instead of the full V⁻¹ V,
//!   same bits), and a per-thread cache of contact states (`cached_contact`) that a faulted
//!   run and its healthy twin share. A cracked run meets many states (a cracked tooth in
//!   contact is a class of its own, [`crate::simulate::frozen_classes`]): the quickstart
//!   builds 1 002 in 24 runs (9 to 82 per run), 17 % of its instructions (callgrind, one
//!   thread: 7.9e9 of 4.60e10; the Schur form 2.5 M a state, V⁻¹ 1.8 M, the pencil's LU 1.2 M).
//!
//! Measured and not shipped (2026-12-24): the rows of V⁻¹ from left eigenvectors
//! (Q(λ)ᵀ y = 0 on the same LU factors, rows uᵀ/(uᵀv)) instead of inverting V. It saved a
//! further 2.3 M instructions per state, but the rows agree with V's exact inverse only to
//! 2e-9 (median; 3e-8 worst) of their size on the quickstart's states, so that
//! V⁻¹ V = I holds to 7e-9 instead of 1e-15, and close eigenvalue pairs of five planets
//! (relative distance 3e-7) need the exact inverse anyway. Nor faer 0.22's eigenvalues in
//! place of nalgebra's Schur form: 3.65 M instructions a state against 2.55 M. Nor fused
//! multiply-adds (FMA) in the AVX2 dot and axpy kernels, the step's complex products, the
//! state update and the mesh solve's row update: 12.8 % fewer instructions for one simulated
//! second of the point case (`sim_profile 2 … point constant` minus `1 …`: 6.075e8 → 5.297e8)
//! and 11.6 % on the dataset path (9.175e8 → 8.110e8), with the accuracy contract's numbers
//! unchanged to two digits (healthy 6.56e-4 / 2.74e-3, N = 5 1.60e-3 / 6.42e-3). But the
//! criterion point case did not get faster on the AMD EPYC host: 97.9 / 67.6 / 66.4 ms
//! without against 69.5 / 68.6 / 74.4 ms with, alternating (the first round was the host
//! waking up). A likely reason, not measured (no hardware counters here): AMD cores issue
//! multiplies and adds to separate pipes, so fusing saves instructions, not issue slots.
//! Fusing would also change every file, and the portable path would need `f64::mul_add` to
//! keep the same bits, a libm call on x86-64 CPUs without FMA.
//!
//! **The mesh solve** (gearsynth 0.13, measured 2026-12-24 on the AMD EPYC (Zen 5) host,
//! criterion point case, alternating builds). Timing only, with wrong results: skipping the
//! 8 × 8 elimination took 65.2 / 64.5 ms to 45.5 / 45.5 ms, −30 % of the wall time for
//! ≈ 11 % of the instructions (its source lines in a callgrind profile). Each step's mesh
//! system sits on the chain of dependent operations from one step to the next
//! (z → δ* → δ → u → z), and elimination is a chain of its own: eight pivots, each a
//! division and a row update, then eight dependent back-substitution divisions. Wider
//! vectors did not help: a build for the host's own CPU (`-C target-cpu=native`, AVX-512) ran
//! 59.3 / 61.9 ms against 61.6 / 59.9 ms, and FMA (above) saved instructions but no time.
//! (That the step as a whole waits on its chain was refuted later: "Two runs side by side",
//! below.) The Neumann series
//! (`solve_neumann`, 6.4 matrix–vector products a step on average, each with a short
//! tree of additions) replaced it: 66.7 / 66.0 / 63.8 ms → 56.3 / 57.3 / 51.4 ms (−15 %);
//! instructions for one warm simulated second (`sim_profile 2 …` minus `1 …`) point
//! 6.075e8 → 5.617e8 (−7.5 %), dataset path 9.174e8 → 8.717e8 (−5.0 %), benchmark-v1 with 4
//! runs 3.294e10 → 3.179e10 (−3.5 %). The series stops at 1e-16 of the right-hand side, so it
//! gives elimination's answer to rounding: the accuracy contract's numbers are unchanged to
//! three digits (healthy 6.56e-4 / 2.74e-3, N = 5 1.60e-3 / 6.42e-3), and the quickstart's
//! float32 vibration differs in the last bit of 11 % of its samples (1.1e-7 of its RMS), but
//! that changes the files, hence the version. Not taken: the product form
//! (I − A)(I + A²)(I + A⁴), fewer dependent steps but two 8 × 8 matrix products, was slower
//! (69.5 / 68.7 / 70.4 ms against 64.8 / 62.4 / 62.5 ms); and making k and e independent of
//! h_vib, which would take their evaluation off the chain, gained ≈ 3 % (timing only,
//! 53.9 / 53.1 → 52.7 / 51.1 ms), so it is not the next limit. Measured later and not kept
//! either: stopping at a bitwise fixed point of the iteration (the same bits by construction)
//! cost +0.9 % on the dataset path (`sim_profile 2 … band constant` minus `1 …`, 7.757e8 →
//! 7.826e8), because the iteration almost never stalls before its bound. A stop at 1e-12
//! instead of 1e-16 (`NEUMANN_TOL`), −1.3 % there, changes the files and came with 0.14.0.
//!
//! A regular step was ≈ 5 700 instructions in 0.8.0 (≈ 4 000 flops: the mesh system, the
//! predictor, the mesh input and the impulse quadrature, and every second step the outputs),
//! ≈ 6 700 with the integrals in 0.10.0 and ≈ 6 200 in 0.11.0 at constant speed. 0.12.0 takes
//! three steps where 0.11.0 took four (1/120 000 s), and its contact states cost ≈ 5.8 M
//! instructions instead of ≈ 7.9 M (the real inverse of the eigenvector matrix, a split-complex
//! LU for the inverse iteration): `sim_profile 1 exponential point constant` 9.28e8 → 7.47e8,
//! `band constant` 1.27e9 → 1.14e9 (2026-12-24). After 0.12.0, with the same bits: the mesh
//! system's G s summed column by column (`StepCoef::gt`) and its matrix by an AVX2 product (`Kernels::mul`),
//! the stiffness table's cell index without the saturating conversion, the transmission
//! errors in a vector loop, and the φ-functions four modes at a time (`Phis4`): one simulated
//! second with the contact states built, point 6.78e8 → 6.07e8, dataset path 1.01e9 → 9.40e8
//! (−10.4 % and −7.3 %; benchmark-v1 with 4 runs 3.640e10 → 3.416e10).
//!
//! After 0.13.0, with the same bits (2026-12-24): rows of dot products against one vector four
//! at a time (`Kernels::dot4`: the vector loaded once for four rows and the four partial-sum
//! registers reduced together, each row's additions in the order of `Kernels::dot`) wherever a
//! step, a contact change or an output takes many (the mesh deflections, the speed terms, the
//! rotation between states, the outputs and the integrals, the G of a split step), and sums of
//! columns four at a time (`Kernels::axpy4`: y loaded and stored once for four updates, each
//! element's additions in order) for G s, B_m u and the input at a contact change; with the
//! two output changes above and the right-hand side's mesh stiffnesses in plain loops
//! (`crate::simulate`): one warm simulated second, point 5.617e8 → 5.120e8 (−8.8 %), dataset
//! path 8.717e8 → 7.757e8 (−11.0 %), +200 rpm ramp 1.087e9 → 9.71e8 (before the column sums);
//! benchmark-v1 with 4 runs 3.179e10 → 2.897e10 (−8.9 %), the files identical.
//!
//! Then (2026-12-25, same bits): the step's element-wise loops (the mesh sums and their
//! midpoint values, Δk and s, u₁, the input ĝ T, the speed terms' r) were scalar, because
//! LLVM cannot prove the work buffers disjoint once `step` is inlined (they are fields of one
//! struct), so it neither vectorised them nor reordered their stores. Through `lanes`, which
//! loads a chunk of four into locals, computes and stores output by output, they are vector
//! loops: one warm simulated second 7.736e8 → 7.157e8 instructions on the dataset path
//! (−7.5 %), point 5.120e8 → 4.932e8 (−3.7 %), +200 rpm ramp 9.905e8 → 9.537e8 (−3.7 %);
//! benchmark-v1 with 4 runs 2.878e10 → 2.745e10 (−4.6 %), the files identical.
//! Then, for gearsynth 0.14.0 (changes the files in their last bits): ∫z and ∬z from z itself
//! (above, S₁ and S₂), evaluated where read. It removes 8 of the step's 12 complex products a
//! mode (≈ 900 → 310 instructions a step) and the eight ∫z, ∬z weight vectors of every step
//! length. Its loops through `lanes` stayed scalar with their five to eight inputs spilled
//! (≈ +680 instructions a step; the dataset path rose 7.157e8 → 7.788e8), so they are functions
//! of their own with every slice a direct argument, which LLVM knows disjoint, compiled for
//! AVX2 on that path (`input_sums`, `input_sums_mid`, `integrals_from_state`; slices passed
//! in arrays cost 2.7 % more): 7.157e8 → 6.770e8 (−5.4 %) on the dataset path, and without
//! the per-step ∫z, ∬z weights of split steps a further −1.5 %.
//!
//! **Two runs side by side, measured and not kept** (2026-12-24). If the step were bound by its
//! chain of dependent operations (above), two independent runs stepped in one loop, phase by
//! phase in turn (predictor, mesh state, solve, update, history; the same bits per run), would
//! fill the idle issue slots. They do not: the pair took 1.85× the time of one run on the
//! point case (two copies of it: 95–121 ms against 53–62 ms alone) and 2.07× on the dataset path
//! (174–181 ms against 83–88 ms), alternating, three rounds. So the core is busy, and what a
//! step costs is its instruction count; the 30 % that skipping the solve saved was more than
//! its chain.

// Index loops over several parallel arrays are the clearest form of this numerical code.
#![allow(clippy::needless_range_loop)]

use std::cell::RefCell;
use std::hash::{Hash, Hasher};

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};
use crate::integrate::{Integrator, OutputGrid};
use crate::signals::IntegrationStats;

type C64 = Complex<f64>;

/// Largest step (s): 1/120 000 s, two thirds of the spacing of the 4× oversampled grid of a
/// 20 kHz output (p = 3 steps per two grid spacings, the middle grid point from the dense
/// output, module doc; six steps per 20 kHz point sample). Until gearsynth 0.11 it was
/// 1/160 000 s, two steps per grid spacing.
pub const MAX_STEP_S: f64 = 1.0 / 120_000.0;

/// Lattice points between evaluations of the speed terms (`sp`, `ltre` and `ltim` of
/// `Contact`): 4, i.e. at 30 kHz with the 1/120 000 s step; in between they are linearly
/// extrapolated from the last two evaluations (module doc). 2 until gearsynth 0.13.
pub const SPEED_STRIDE: i64 = 4;

/// The reduced (elastic modal) linear model of [`ContactSystem`], see the module doc.
/// Matrices are row-major.
#[derive(Debug, Clone)]
pub struct ModalModel {
    /// Physical DOFs n.
    pub ndof: usize,
    /// Elastic modes m (n minus the rigid-body modes).
    pub modes: usize,
    /// Meshes nm.
    pub meshes: usize,
    /// Φ (n × m), mass-normalised elastic mode shapes: q = Φ η.
    pub phi: Vec<f64>,
    /// Diagonal of M (kg), for η = Φᵀ M q.
    pub mass: Vec<f64>,
    /// ω_i (rad/s) of the mean-stiffness system.
    pub omega: Vec<f64>,
    /// Modal damping 2 ζ ω_i (1/s).
    pub damping: Vec<f64>,
    /// Mesh vectors w_j = Φᵀ v_j (nm × m).
    pub w: Vec<f64>,
    /// Mean mesh stiffness k̄_j of the modal basis (N/m).
    pub k_mean: Vec<f64>,
    /// ĝ = Φᵀ (load per N·m of sun torque) (1/kg^½ per N·m… in modal units).
    pub load: Vec<f64>,
    /// Ĝ = Φᵀ G Φ (m × m), antisymmetric.
    pub gyro: Vec<f64>,
    /// K̂_Ω = Φᵀ K_Ω Φ (m × m), symmetric.
    pub centripetal: Vec<f64>,
    /// The translational DOF pairs (x, y, mass m in kg) of every member, the only DOFs that
    /// G and K_Ω act on (G = 2m [[0, −1], [1, 0]] and K_Ω = m I₂ on each pair): the speed
    /// terms are computed through these 2(N + 3) DOFs instead of the m modes (`Contact::sp`).
    pub pairs: Vec<(usize, usize, f64)>,
    /// h_vib = Σ_i hvib_i η_i: vibratory mesh coordinate (mesh cycles).
    pub hvib: Vec<f64>,
    /// Reference carrier speed Ω_r (rad/s) of the frozen gyroscopic and centripetal terms.
    pub omega_ref: f64,
    /// True when Ω(t) = Ω_r for all t (constant speed): the speed terms vanish.
    pub constant_speed: bool,
}

/// A system the exponential integrator can step: the reduced linear model plus the
/// time-dependent scalars of the mesh input.
pub trait ContactSystem {
    /// The reduced linear model.
    fn modal(&self) -> &ModalModel;
    /// Next contact change (or speed-profile kink) strictly after t, if any.
    fn next_break(&self, t: f64) -> Option<f64>;
    /// Select the smooth stiffness piece of every mesh at time t (strictly inside a segment)
    /// for the following [`ContactSystem::mesh_state`] calls; write each mesh's contact class
    /// into `key` and its frozen stiffness k̂_j (N/m) into `k_frozen`. Two segments with equal
    /// keys must have equal frozen stiffnesses.
    fn select_contact(&mut self, t: f64, key: &mut [u16], k_frozen: &mut [f64]);
    /// Mesh stiffness k_j (N/m, on the selected pieces) and transmission error e_j (m) at time
    /// t for the vibratory mesh coordinate `h_vib` (mesh cycles).
    fn mesh_state(&mut self, t: f64, h_vib: f64, k: &mut [f64], e: &mut [f64]);
    /// Carrier speed Ω_c(t) (rad/s).
    fn omega_c(&self, t: f64) -> f64;
    /// Sun torque T(t) (N·m).
    fn torque(&self, t: f64) -> f64;
}

/// |x|² below which [`phis`] sums the Taylor series (|x| < 1.2).
const PHI_SERIES_R2: f64 = 1.44;

/// φ₀..φ₄ of a complex argument (module doc; φ₄(x) = (eˣ − 1 − x − x²/2 − x³/6)/x⁴).
///
/// For |x| < 1.2 (every regular step: |λτ| ≤ 1.10 for the 21 kHz mode at 1/120 000 s), φ₄
/// from its Taylor series Σ xⁱ/(i + 4)! (16 terms, truncation < 2e-16 relative), then the
/// others by the backward recurrence φ_k = x φ_{k+1} + 1/k!, which is stable there (an error in
/// φ_{k+1} enters φ_k multiplied by |x| |φ_{k+1}/φ_k| ≈ |x|/(k + 1)). Above, the closed forms
/// φ₀ = eˣ, φ_{k+1} = (φ_k − 1/k!)/x, which do not cancel there. Relative error ≈ 1e-15 both
/// ways.
fn phis(x: C64) -> [C64; 5] {
    /// 1/(i + 4)! for i = 0..16.
    const INV_FACT4: [f64; 16] = inverse_factorials(4);
    let one = C64::new(1.0, 0.0);
    if x.norm_sqr() < PHI_SERIES_R2 {
        let mut p4 = C64::new(INV_FACT4[15], 0.0);
        for &c in INV_FACT4[..15].iter().rev() {
            p4 = p4 * x + c;
        }
        let p3 = p4 * x + 1.0 / 6.0;
        let p2 = p3 * x + 0.5;
        let p1 = p2 * x + 1.0;
        let p0 = p1 * x + 1.0;
        [p0, p1, p2, p3, p4]
    } else {
        let e = x.exp();
        let p1 = (e - one) / x;
        let p2 = (p1 - one) / x;
        let p3 = (p2 - one * 0.5) / x;
        let p4 = (p3 - one / 6.0) / x;
        [e, p1, p2, p3, p4]
    }
}

/// 1/(i + k)! for i = 0..16, the Taylor coefficients of φ_k (the factorials are exact in f64
/// up to 22!, and the products are formed in the same order for every k).
const fn inverse_factorials(k: usize) -> [f64; 16] {
    let mut f = 1.0;
    let mut j = 2;
    while j <= k {
        f *= j as f64;
        j += 1;
    }
    let mut out = [0.0; 16];
    let mut i = 0;
    while i < 16 {
        out[i] = 1.0 / f;
        f *= (i + k + 1) as f64;
        i += 1;
    }
    out
}

/// Complex vectors are stored **split**: a vector v of m complex numbers is the 2m reals
/// [Re v₀ … Re v_{m−1}, Im v₀ … Im v_{m−1}], so that element-wise complex products are plain
/// vectorisable loops over the two halves, and Re(c · z) is one real [`dot`] of a row stored by
/// [`re_rows`] with the split z.
fn split(v: &[C64]) -> Vec<f64> {
    v.iter()
        .map(|c| c.re)
        .chain(v.iter().map(|c| c.im))
        .collect()
}

/// Element i of a split vector of m complex numbers.
#[inline(always)]
fn put(v: &mut [f64], m: usize, i: usize, c: C64) {
    v[i] = c.re;
    v[m + i] = c.im;
}

/// out = Σ_k a_k ⊙ b_k over (a, b) pairs of split vectors of m complex numbers (⊙: element-wise
/// complex product), each product summed in the order given.
#[inline(always)]
fn cmul_sum<const K: usize>(out: &mut [f64], m: usize, terms: [(&[f64], &[f64]); K]) {
    let (ore, oim) = out[..2 * m].split_at_mut(m);
    for i in 0..m {
        let (mut re, mut im) = (0.0, 0.0);
        for (a, b) in terms {
            let (ar, ai, br, bi) = (a[i], a[m + i], b[i], b[m + i]);
            re += ar * br - ai * bi;
            im += ar * bi + ai * br;
        }
        ore[i] = re;
        oim[i] = im;
    }
}

/// Element-wise `outs[k][j] ← f(ins[·][j], outs[·][j])[k]` for j < n, in chunks of four:
/// each chunk's elements are loaded into locals, computed and then stored, so that LLVM's
/// superword vectoriser turns a chunk into vector instructions. The step's buffers are
/// fields of one struct, which LLVM cannot prove disjoint once `step` is inlined, and the
/// plain loops over them stayed scalar (eight mesh values or 2m modal ones a loop). Every
/// element sees exactly the operations of `f`, so the results are bit for bit those of the
/// plain loop.
#[inline(always)]
fn lanes<const I: usize, const O: usize>(
    n: usize,
    ins: [&[f64]; I],
    outs: [&mut [f64]; O],
    f: impl Fn([f64; I], [f64; O]) -> [f64; O],
) {
    // (A length check instead of re-slicing by `map`, which LLVM does not always inline.)
    assert!(ins.iter().all(|v| v.len() >= n) && outs.iter().all(|v| v.len() >= n));
    let mut j = 0;
    while j + 4 <= n {
        let mut x = [[0.0; I]; 4];
        let mut y = [[0.0; O]; 4];
        for l in 0..4 {
            for k in 0..I {
                x[l][k] = ins[k][j + l];
            }
            for k in 0..O {
                y[l][k] = outs[k][j + l];
            }
        }
        for l in 0..4 {
            y[l] = f(x[l], y[l]);
        }
        // Output by output, so that a chunk's four stores to one output are adjacent
        // (combining stores interleaved with another output's would need the two disjoint).
        for k in 0..O {
            for l in 0..4 {
                outs[k][j + l] = y[l][k];
            }
        }
        j += 4;
    }
    while j < n {
        let mut x = [0.0; I];
        let mut y = [0.0; O];
        for k in 0..I {
            x[k] = ins[k][j];
        }
        for k in 0..O {
            y[k] = outs[k][j];
        }
        let y = f(x, y);
        for k in 0..O {
            outs[k][j] = y[k];
        }
        j += 1;
    }
}

/// Defines `fn $name<K: Kernels>(args)`, an element-wise loop over slices, from its signature
/// and body written once. On the AVX2 path (`K::AVX2`) it runs the body as a function of its
/// own, compiled for AVX2 and never inlined, so that its slices are direct reference arguments,
/// which LLVM knows disjoint (noalias) and vectorises; inlined into the step, where the
/// buffers are fields of one struct, such loops stay scalar (module doc, "Then (2026-12-25 …)";
/// the slices passed as an array instead cost 2.7 % more on the dataset path). Both paths run
/// the same operations per element, so they give the same bits.
macro_rules! slice_kernel {
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        #[inline(always)]
        fn $name<K: Kernels>($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            /// # Safety
            /// The CPU must support AVX2.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[inline(never)]
            unsafe fn avx2($($arg: $ty),*) {
                body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if K::AVX2 {
                // SAFETY: `AVX2` is true only for `Avx2`, which runs only on CPUs with AVX2.
                return unsafe { avx2($($arg),*) };
            }
            body($($arg),*)
        }
    };
}

slice_kernel! {
    /// The modal input sums of a regular step, from the step's input polynomial
    /// (g₀ = g(t), g₁ = g(t + τ), g_m its history value; weights w, v of `StepCoef`):
    ///
    /// ```text
    /// G₁ ← G₁ + (w₀ g₀ + w₁ g₁ + w_m g_m)                  ∫ g over the step
    /// G₂ ← G₂ + τ G₁,old + (v₀ g₀ + v₁ g₁ + v_m g_m)      ∬ g, the step's share and G₁'s
    /// ```
    ///
    /// G₁, G₂ (split complex, 2m numbers) are the integrals of the modal input since the
    /// contact state was entered, so that ∫z and ∬z follow from z where they are read
    /// ([`integrals_from_state`]).
    fn input_sums(
        g1: &mut [f64],
        g2: &mut [f64],
        x0: &[f64],
        x1: &[f64],
        xm: &[f64],
        w: [f64; 3],
        v: [f64; 3],
        tau: f64,
    ) {
        let n = g1.len();
        let (g2, x0, x1, xm) = (&mut g2[..n], &x0[..n], &x1[..n], &xm[..n]);
        let ([w0, w1, wm], [v0, v1, vm]) = (w, v);
        for i in 0..n {
            let a = g1[i];
            g1[i] = a + (w0 * x0[i] + w1 * x1[i] + wm * xm[i]);
            g2[i] += tau * a + (v0 * x0[i] + v1 * x1[i] + vm * xm[i]);
        }
    }
}

slice_kernel! {
    /// The input sums at the middle of a step (`MidCoef`'s weights w, v over τ/2, h = τ/2),
    /// from the sums a₁ = G₁, a₂ = G₂ at its start, without moving them:
    /// o₁ = a₁ + Σ w_k g_k, o₂ = a₂ + h a₁ + Σ v_k g_k (as [`input_sums`]).
    fn input_sums_mid(
        o1: &mut [f64],
        o2: &mut [f64],
        a1: &[f64],
        a2: &[f64],
        x0: &[f64],
        x1: &[f64],
        xm: &[f64],
        w: [f64; 3],
        v: [f64; 3],
        h: f64,
    ) {
        let n = o1.len();
        let (o2, a1, a2) = (&mut o2[..n], &a1[..n], &a2[..n]);
        let (x0, x1, xm) = (&x0[..n], &x1[..n], &xm[..n]);
        let ([w0, w1, wm], [v0, v1, vm]) = (w, v);
        for i in 0..n {
            o1[i] = a1[i] + (w0 * x0[i] + w1 * x1[i] + wm * xm[i]);
            o2[i] = a2[i] + h * a1[i] + (v0 * x0[i] + v1 * x1[i] + vm * xm[i]);
        }
    }
}

slice_kernel! {
    /// One integral of the modal coordinates from the state itself (split complex, m modes;
    /// m = 1/λ split, the contact state's `ilam`):
    ///
    /// ```text
    /// s = (a − e c − G) ⊙ (1/λ)
    /// ```
    ///
    /// For ż = λz + g within a contact state entered at t_s with z(t_s) = z_s, integrating
    /// gives λ ∫z = z − z_s − ∫g, so a = z, c = z_s, e = 1, G = G₁ gives S₁ = ∫_{t_s}^t z; and
    /// λ ∬z = ∫z − (t − t_s) z_s − ∬g, so a = S₁, e = t − t_s, G = G₂ gives S₂ (exponential
    /// integrators, Hochbruck & Ostermann 2010, Sec. 2: the φ-function recursion
    /// φ_{k+1}(x) = (φ_k(x) − 1/k!)/x applied to the sums). Units: those of z times s (S₁) or
    /// s² (S₂). Every elastic mode has |λ| ≥ its ω > 0.
    fn integrals_from_state(
        sr: &mut [f64],
        si: &mut [f64],
        ar: &[f64],
        ai: &[f64],
        cr: &[f64],
        ci: &[f64],
        gr: &[f64],
        gi: &[f64],
        mr: &[f64],
        mi: &[f64],
        e: f64,
    ) {
        let n = sr.len();
        let si = &mut si[..n];
        let (ar, ai, cr, ci) = (&ar[..n], &ai[..n], &cr[..n], &ci[..n]);
        let (gr, gi, mr, mi) = (&gr[..n], &gi[..n], &mr[..n], &mi[..n]);
        for i in 0..n {
            let (br, bi) = (ar[i] - e * cr[i] - gr[i], ai[i] - e * ci[i] - gi[i]);
            sr[i] = br * mr[i] - bi * mi[i];
            si[i] = br * mi[i] + bi * mr[i];
        }
    }
}

/// Σ aᵢ bᵢ with four independent partial sums (the compiler keeps the order of a single
/// floating-point sum, so one accumulator would be latency-bound).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let (ac, ar) = a.split_at(a.len() - a.len() % 4);
    let (bc, br) = b.split_at(ac.len());
    let mut acc = [0.0f64; 4];
    for (x, y) in ac.chunks_exact(4).zip(bc.chunks_exact(4)) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ar.iter().zip(br) {
        s += x * y;
    }
    s
}

/// Which compiled form of the step runs: 0 (normal) the AVX2 kernels where the CPU has them
/// and the loop compiled for the model's size; 1 the portable kernels; 2 the portable kernels
/// and the loop compiled for any size. For the test that all give the same bits (files must
/// not depend on the machine that made them).
#[doc(hidden)]
pub static KERNEL_CHOICE: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// The vector kernels of the step. [`Portable`] is plain Rust; [`Avx2`] does the same
/// operations in the same order with 256-bit registers (no FMA), so both give the same bits.
/// (The compiler vectorises [`dot`]'s four partial sums only two at a time: 140 instructions
/// for a dot product of 40 against 61 with the AVX2 form.)
trait Kernels {
    /// Whether these are the AVX2 kernels (then [`slice_kernel!`]'s functions run their AVX2
    /// build).
    const AVX2: bool = false;
    /// Σ aᵢ bᵢ exactly as [`dot`].
    fn dot(a: &[f64], b: &[f64]) -> f64;
    /// The four dot products Σ a_r,i bᵢ (r = 0 … 3, every a_r as long as b), each exactly as
    /// [`Kernels::dot`]: the AVX2 form loads b once for all four rows and reduces the four
    /// partial-sum registers together.
    fn dot4(a: [&[f64]; 4], b: &[f64]) -> [f64; 4];
    /// [`Kernels::axpy4`] inlined into the caller (as [`Kernels::dot4_inline`]).
    #[inline(always)]
    fn axpy4_inline(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]) {
        Self::axpy4(y, alpha, x)
    }
    /// [`Kernels::dot`] inlined into the caller (as [`Kernels::dot4_inline`]).
    #[inline(always)]
    fn dot_inline(a: &[f64], b: &[f64]) -> f64 {
        Self::dot(a, b)
    }
    /// [`Kernels::dot4`] inlined into the caller, for the step's own products, whose lengths
    /// are compile-time constants there (the loop then unrolls): only for code that runs
    /// inside [`ExpIntegrator::grid_avx2`] (elsewhere the AVX2 form would call its
    /// intrinsics one by one).
    #[inline(always)]
    fn dot4_inline(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
        Self::dot4(a, b)
    }
    /// y ← y + α x (y and x of equal length).
    fn axpy(y: &mut [f64], alpha: f64, x: &[f64]);
    /// y ← y + α₀ x₀, then + α₁ x₁, + α₂ x₂, + α₃ x₃: element for element the four
    /// [`Kernels::axpy`]s in turn (every x_r as long as y); the AVX2 form loads and stores y
    /// once for the four.
    fn axpy4(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]);
    /// out ← a ⊙ b, element by element (all of equal length).
    fn mul(out: &mut [f64], a: &[f64], b: &[f64]);
}

/// Kernels in plain Rust.
struct Portable;

impl Kernels for Portable {
    #[inline(always)]
    fn dot(a: &[f64], b: &[f64]) -> f64 {
        dot(a, b)
    }

    #[inline(always)]
    fn dot4(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
        [dot(a[0], b), dot(a[1], b), dot(a[2], b), dot(a[3], b)]
    }

    #[inline(always)]
    fn axpy(y: &mut [f64], alpha: f64, x: &[f64]) {
        for (v, w) in y.iter_mut().zip(x) {
            *v += alpha * w;
        }
    }

    #[inline(always)]
    fn axpy4(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]) {
        for r in 0..4 {
            Self::axpy(y, alpha[r], x[r]);
        }
    }

    #[inline(always)]
    fn mul(out: &mut [f64], a: &[f64], b: &[f64]) {
        for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
            *o = x * y;
        }
    }
}

/// Kernels with AVX2 intrinsics. Only used on the path that [`ExpIntegrator::grid_cpu`] takes
/// after checking that the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Kernels for Avx2 {
    const AVX2: bool = true;

    #[inline(always)]
    fn dot(a: &[f64], b: &[f64]) -> f64 {
        // SAFETY: reached only from `grid_avx2`, which runs only on CPUs with AVX2.
        unsafe { dot_avx2(a, b) }
    }

    #[inline(always)]
    fn dot4(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
        // SAFETY: as in `dot`.
        unsafe { dot4_avx2(a, b) }
    }

    #[inline(always)]
    fn dot4_inline(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
        // SAFETY: as in `dot`.
        unsafe { dot4_body(a, b) }
    }

    #[inline(always)]
    fn dot_inline(a: &[f64], b: &[f64]) -> f64 {
        // SAFETY: as in `dot`.
        unsafe { dot_body(a, b) }
    }

    #[inline(always)]
    fn axpy4_inline(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]) {
        // SAFETY: as in `dot`.
        unsafe { axpy4_body(y, alpha, x) }
    }

    #[inline(always)]
    fn axpy(y: &mut [f64], alpha: f64, x: &[f64]) {
        // SAFETY: as in `dot`.
        unsafe { axpy_avx2(y, alpha, x) }
    }

    #[inline(always)]
    fn axpy4(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]) {
        // SAFETY: as in `dot`.
        unsafe { axpy4_avx2(y, alpha, x) }
    }

    #[inline(always)]
    fn mul(out: &mut [f64], a: &[f64], b: &[f64]) {
        // SAFETY: as in `dot`.
        unsafe { mul_avx2(out, a, b) }
    }
}

/// [`dot`] with one 256-bit accumulator holding its four partial sums.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
    // SAFETY: the caller's.
    unsafe { dot_body(a, b) }
}

/// The body of [`dot_avx2`], always inlined (as [`dot4_body`]).
///
/// # Safety
/// As [`dot4_body`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn dot_body(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len();
    let b = &b[..n];
    let chunks = n / 4;
    let mut acc = _mm256_setzero_pd();
    for i in 0..chunks {
        // SAFETY: 4i + 3 < n for both slices.
        let (x, y) = unsafe {
            (
                _mm256_loadu_pd(a.as_ptr().add(4 * i)),
                _mm256_loadu_pd(b.as_ptr().add(4 * i)),
            )
        };
        acc = _mm256_add_pd(acc, _mm256_mul_pd(x, y));
    }
    let mut t = [0.0f64; 4];
    // SAFETY: t holds four f64.
    unsafe { _mm256_storeu_pd(t.as_mut_ptr(), acc) };
    let mut s = (t[0] + t[1]) + (t[2] + t[3]);
    for i in 4 * chunks..n {
        s += a[i] * b[i];
    }
    s
}

/// Four [`dot_avx2`]s against one b: per row the same products, the same 256-bit partial
/// sums in the same order, and the same reduction (t₀ + t₁) + (t₂ + t₃) — `hadd` forms
/// t₀ + t₁ and t₂ + t₃ of two rows at once — then the same scalar tail; so the same bits, for
/// 13 instructions per four elements of four rows instead of 16, and one reduction instead
/// of four.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn dot4_avx2(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
    // SAFETY: the caller's.
    unsafe { dot4_body(a, b) }
}

/// The body of [`dot4_avx2`], always inlined: into `dot4_avx2`, and through
/// [`Kernels::dot4_inline`] into the AVX2 step.
///
/// # Safety
/// The CPU must support AVX2, and the caller must be compiled with it for the intrinsics to
/// become single instructions.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn dot4_body(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
    use std::arch::x86_64::*;
    let n = b.len();
    let rows = [&a[0][..n], &a[1][..n], &a[2][..n], &a[3][..n]];
    let chunks = n / 4;
    let mut c = [_mm256_setzero_pd(); 4];
    for i in 0..chunks {
        // SAFETY: 4i + 3 < n for all five slices.
        unsafe {
            let y = _mm256_loadu_pd(b.as_ptr().add(4 * i));
            for (c, row) in c.iter_mut().zip(rows) {
                *c = _mm256_add_pd(
                    *c,
                    _mm256_mul_pd(_mm256_loadu_pd(row.as_ptr().add(4 * i)), y),
                );
            }
        }
    }
    let [c0, c1, c2, c3] = c;
    // [t₀ + t₁ of rows 0, 1, t₂ + t₃ of rows 0, 1] and the same for rows 2, 3; then the
    // halves added: (t₀ + t₁) + (t₂ + t₃) of every row.
    let h01 = _mm256_hadd_pd(c0, c1);
    let h23 = _mm256_hadd_pd(c2, c3);
    let lo = _mm256_permute2f128_pd::<0x20>(h01, h23);
    let hi = _mm256_permute2f128_pd::<0x31>(h01, h23);
    let mut s = [0.0f64; 4];
    // SAFETY: s holds four f64.
    unsafe { _mm256_storeu_pd(s.as_mut_ptr(), _mm256_add_pd(lo, hi)) };
    for i in 4 * chunks..n {
        for (s, row) in s.iter_mut().zip(rows) {
            *s += row[i] * b[i];
        }
    }
    s
}

/// out_r = [`Kernels::dot`] of row r of `rows` (rows of `v.len()` numbers) with v, for r in
/// 0 … out.len() − 1, four rows at a time ([`Kernels::dot4`]).
#[inline(always)]
fn dot_rows<K: Kernels>(rows: &[f64], v: &[f64], out: &mut [f64]) {
    dot_rows_by::<K, false>(rows, v, out);
}

/// [`dot_rows`] by [`Kernels::dot4_inline`] and [`Kernels::dot_inline`]: for the step's own
/// products, inside the AVX2 loop, where the row length is a constant and the loop unrolls.
/// With the same for h_vib and for the outputs' projections ([`dot_rows_at_inline`]): −1.1 %
/// of the dataset path's instructions at constant speed, −2.0 % on a ramp (the speed terms'
/// rows), the same bits.
#[inline(always)]
fn dot_rows_inline<K: Kernels>(rows: &[f64], v: &[f64], out: &mut [f64]) {
    dot_rows_by::<K, true>(rows, v, out);
}

#[inline(always)]
fn dot_by<K: Kernels, const INLINE: bool>(a: &[f64], b: &[f64]) -> f64 {
    if INLINE {
        K::dot_inline(a, b)
    } else {
        K::dot(a, b)
    }
}

#[inline(always)]
fn dot4_by<K: Kernels, const INLINE: bool>(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
    if INLINE {
        K::dot4_inline(a, b)
    } else {
        K::dot4(a, b)
    }
}

#[inline(always)]
fn dot_rows_by<K: Kernels, const INLINE: bool>(rows: &[f64], v: &[f64], out: &mut [f64]) {
    let len = v.len();
    let row = |r: usize| &rows[r * len..(r + 1) * len];
    let n = out.len();
    let mut r = 0;
    while r + 4 <= n {
        out[r..r + 4].copy_from_slice(&dot4_by::<K, INLINE>(
            [row(r), row(r + 1), row(r + 2), row(r + 3)],
            v,
        ));
        r += 4;
    }
    for r in r..n {
        out[r] = dot_by::<K, INLINE>(row(r), v);
    }
}

/// `put(i, d)` with d = [`Kernels::dot`] of row i of `rows` (rows of `v.len()` numbers) with
/// v, for every i in `idx` in order, four rows at a time ([`Kernels::dot4`]).
#[inline(always)]
fn dot_rows_at<K: Kernels>(rows: &[f64], idx: &[usize], v: &[f64], put: impl FnMut(usize, f64)) {
    dot_rows_at_by::<K, false>(rows, idx, v, put);
}

/// [`dot_rows_at`] by [`Kernels::dot4_inline`] (as [`dot_rows_inline`]), for the outputs
/// at grid points inside the AVX2 loop.
#[inline(always)]
fn dot_rows_at_inline<K: Kernels>(
    rows: &[f64],
    idx: &[usize],
    v: &[f64],
    put: impl FnMut(usize, f64),
) {
    dot_rows_at_by::<K, true>(rows, idx, v, put);
}

#[inline(always)]
fn dot_rows_at_by<K: Kernels, const INLINE: bool>(
    rows: &[f64],
    idx: &[usize],
    v: &[f64],
    mut put: impl FnMut(usize, f64),
) {
    let len = v.len();
    let row = |r: usize| &rows[r * len..(r + 1) * len];
    let mut groups = idx.chunks_exact(4);
    for g in &mut groups {
        let d = dot4_by::<K, INLINE>([row(g[0]), row(g[1]), row(g[2]), row(g[3])], v);
        for (&i, d) in g.iter().zip(d) {
            put(i, d);
        }
    }
    for &i in groups.remainder() {
        put(i, dot_by::<K, INLINE>(row(i), v));
    }
}

/// y ← y + α x with 256-bit registers, element for element as [`Portable::axpy`].
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn axpy_avx2(y: &mut [f64], alpha: f64, x: &[f64]) {
    use std::arch::x86_64::*;
    let n = y.len();
    let x = &x[..n];
    let chunks = n / 4;
    let av = _mm256_set1_pd(alpha);
    for i in 0..chunks {
        // SAFETY: 4i + 3 < n for both slices.
        unsafe {
            let p = y.as_mut_ptr().add(4 * i);
            let v = _mm256_add_pd(
                _mm256_loadu_pd(p),
                _mm256_mul_pd(av, _mm256_loadu_pd(x.as_ptr().add(4 * i))),
            );
            _mm256_storeu_pd(p, v);
        }
    }
    for i in 4 * chunks..n {
        y[i] += alpha * x[i];
    }
}

/// Four [`axpy_avx2`]s in turn with one load and one store of y per four elements: element
/// for element (((y + α₀x₀) + α₁x₁) + α₂x₂) + α₃x₃, as the four calls, so the same bits.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn axpy4_avx2(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]) {
    // SAFETY: the caller's.
    unsafe { axpy4_body(y, alpha, x) }
}

/// The body of [`axpy4_avx2`], always inlined (as [`dot4_body`]).
///
/// # Safety
/// As [`dot4_body`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn axpy4_body(y: &mut [f64], alpha: [f64; 4], x: [&[f64]; 4]) {
    use std::arch::x86_64::*;
    let n = y.len();
    let cols = [&x[0][..n], &x[1][..n], &x[2][..n], &x[3][..n]];
    let chunks = n / 4;
    let av = [
        _mm256_set1_pd(alpha[0]),
        _mm256_set1_pd(alpha[1]),
        _mm256_set1_pd(alpha[2]),
        _mm256_set1_pd(alpha[3]),
    ];
    for i in 0..chunks {
        // SAFETY: 4i + 3 < n for all five slices.
        unsafe {
            let p = y.as_mut_ptr().add(4 * i);
            let mut v = _mm256_loadu_pd(p);
            for (a, col) in av.iter().zip(cols) {
                v = _mm256_add_pd(
                    v,
                    _mm256_mul_pd(*a, _mm256_loadu_pd(col.as_ptr().add(4 * i))),
                );
            }
            _mm256_storeu_pd(p, v);
        }
    }
    for i in 4 * chunks..n {
        let mut v = y[i];
        for (a, col) in alpha.iter().zip(cols) {
            v += a * col[i];
        }
        y[i] = v;
    }
}

/// y ← y + Σ_c α_c x_c over the columns c of `cols` (columns of `y.len()` numbers) in order,
/// element for element as one [`Kernels::axpy`] per column, four columns at a time
/// ([`Kernels::axpy4`]).
#[inline(always)]
fn axpy_cols<K: Kernels>(y: &mut [f64], alpha: &[f64], cols: &[f64]) {
    axpy_cols_by::<K, false>(y, alpha, cols);
}

/// [`axpy_cols`] by [`Kernels::axpy4_inline`], for the step (as [`dot_rows_inline`]; G s and
/// B_m u: −0.2 % of the dataset path's instructions, the same bits).
#[inline(always)]
fn axpy_cols_inline<K: Kernels>(y: &mut [f64], alpha: &[f64], cols: &[f64]) {
    axpy_cols_by::<K, true>(y, alpha, cols);
}

#[inline(always)]
fn axpy_cols_by<K: Kernels, const INLINE: bool>(y: &mut [f64], alpha: &[f64], cols: &[f64]) {
    let len = y.len();
    let col = |c: usize| &cols[c * len..(c + 1) * len];
    let n = alpha.len();
    let mut c = 0;
    while c + 4 <= n {
        let a = [alpha[c], alpha[c + 1], alpha[c + 2], alpha[c + 3]];
        let x = [col(c), col(c + 1), col(c + 2), col(c + 3)];
        if INLINE {
            K::axpy4_inline(y, a, x);
        } else {
            K::axpy4(y, a, x);
        }
        c += 4;
    }
    for c in c..n {
        K::axpy(y, alpha[c], col(c));
    }
}

/// out ← a ⊙ b with 256-bit registers, element for element as [`Portable::mul`].
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn mul_avx2(out: &mut [f64], a: &[f64], b: &[f64]) {
    use std::arch::x86_64::*;
    let n = out.len();
    let (a, b) = (&a[..n], &b[..n]);
    let chunks = n / 4;
    for i in 0..chunks {
        // SAFETY: 4i + 3 < n for all three slices.
        unsafe {
            let v = _mm256_mul_pd(
                _mm256_loadu_pd(a.as_ptr().add(4 * i)),
                _mm256_loadu_pd(b.as_ptr().add(4 * i)),
            );
            _mm256_storeu_pd(out.as_mut_ptr().add(4 * i), v);
        }
    }
    for i in 4 * chunks..n {
        out[i] = a[i] * b[i];
    }
}

/// Rows of m complex numbers c (c holds whole rows) stored so that Re(c · z) is one real
/// [`dot`] with a split z: each row as [Re c₀ … Re c_{m−1}, −Im c₀ … −Im c_{m−1}].
/// The rotation of the split modal coordinates of contact state `old` into those of `new`
/// at a contact change, z_new = L₊,new · 2 Re(V₊,old z_old) (the state y = (η, η̇) is
/// continuous there), as one real matrix on the split z: rows 0..m give Re z_new, rows
/// m..2m Im z_new, each Σ_r L_new[i, r] · vyr_old[r, ·] (m, 2m, 2m). One product of 2m × 2m
/// per contact change instead of y = vyr z and then z = L y (since gearsynth 0.15).
fn transition(old: &Contact, new: &Contact, m: usize) -> Vec<f64> {
    let m2 = 2 * m;
    let mut t = vec![0.0; m2 * m2];
    for i in 0..m {
        for r in 0..m2 {
            let (a, b) = (new.lre[i * m2 + r], new.lim[i * m2 + r]);
            let row = &old.vyr[r * m2..(r + 1) * m2];
            for c in 0..m2 {
                t[i * m2 + c] += a * row[c];
                t[(m + i) * m2 + c] += b * row[c];
            }
        }
    }
    t
}

/// Speed forces over mass of the translational pairs from their displacements q_T and
/// velocities q̇_T (x, y per pair): f_x/m = 2 Δω q̇_y + Δω² q_x, f_y/m = −2 Δω q̇_x + Δω² q_y,
/// i.e. f = −(Ω − Ω_r) G q̇ + (Ω² − Ω_r²) K_Ω q with G = 2m [[0, −1], [1, 0]] and K_Ω = m I₂
/// on each pair (Δω = Ω − Ω_r, Δω² = Ω² − Ω_r²; Lin & Parker 1999, rotating carrier frame).
#[inline(always)]
fn speed_forces(dw: f64, dw2: f64, qt: &[f64], qdt: &[f64], f: &mut [f64]) {
    for p in 0..f.len() / 2 {
        let (x, y) = (2 * p, 2 * p + 1);
        f[x] = 2.0 * dw * qdt[y] + dw2 * qt[x];
        f[y] = -2.0 * dw * qdt[x] + dw2 * qt[y];
    }
}

fn re_rows(c: &[C64], m: usize) -> Vec<f64> {
    c.chunks_exact(m)
        .flat_map(|row| row.iter().map(|v| v.re).chain(row.iter().map(|v| -v.im)))
        .collect()
}

/// Weights of g₀, g₁, g₋ over a step of [`StepCoef`] from φ_a, φ_{a+1}, φ_{a+2} (a = 1 for z₁,
/// 2 for ∫z, 3 for ∬z) and the matching power of τ: quadratic ((φ_a − 2φ_{a+2}) s,
/// (φ_{a+1}/2 + φ_{a+2}) s, (φ_{a+2} − φ_{a+1}/2) s), linear ((φ_a − φ_{a+1}) s, φ_{a+1} s, 0).
#[inline(always)]
fn input_weights(quadratic: bool, pa: C64, pb: C64, pc: C64, s: f64) -> (C64, C64, C64) {
    let re = weight_parts(quadratic, pa.re, pb.re, pc.re, s);
    let im = weight_parts(quadratic, pa.im, pb.im, pc.im, s);
    (
        C64::new(re[0], im[0]),
        C64::new(re[1], im[1]),
        C64::new(re[2], im[2]),
    )
}

/// [`input_weights`] on one part (real or imaginary): the weights are complex φ's combined with
/// real factors, so each part follows the same formula.
#[inline(always)]
fn weight_parts(quadratic: bool, a: f64, b: f64, c: f64, s: f64) -> [f64; 3] {
    if quadratic {
        [(a - c * 2.0) * s, (b * 0.5 + c) * s, (c - b * 0.5) * s]
    } else {
        [(a - b) * s, b * s, 0.0]
    }
}

/// Step coefficients of one step length τ, per mode, and the implicit mesh matrix.
///
/// The input g over the step is the polynomial through g(t) = g₀, g(t + τ) = g₁ and, for the
/// quadratic (third-order) form, g(t − τ) = g₋ (previous step of the same length in the same
/// contact state). With ∫₀^τ e^{(τ−s)λ} sᵏ ds = k! τ^{k+1} φ_{k+1}(τλ):
///
/// ```text
/// linear:    z₁ = e z₀ + τ(φ₁ − φ₂) g₀ + τ φ₂ g₁,                 ∫u ≈ τ (u₀ + u₁)/2
/// quadratic: z₁ = e z₀ + τ(φ₁ − 2φ₃) g₀ + τ(φ₂/2 + φ₃) g₁ + τ(φ₃ − φ₂/2) g₋
///            ∫u ≈ τ (5 u₁ + 8 u₀ − u₋)/12
/// ```
///
/// and, for the double integrals ∫₀^τ∫₀^s (displacement-integral and impulse-integral outputs,
/// [`crate::antialias`]):
///
/// ```text
/// linear:    ∬u ≈ τ² (2 u₀ + u₁)/6
/// quadratic: ∬u ≈ τ² (10 u₀ + 3 u₁ − u₋)/24
/// ```
///
/// (for λ → 0 the quadratic weights are the Adams–Moulton ones, 8/12, 5/12, −1/12). The same
/// real weights w of ∫u and v of ∬u integrate the modal input g itself ([`input_sums`]), from
/// which ∫z and ∬z follow exactly ([`integrals_from_state`]): the modal ∫z and ∬z need no
/// per-mode weights of their own (until gearsynth 0.13 they had eight, from φ₁ … φ₅).
/// All per-mode weights are split complex vectors ([`split`]).
#[derive(Debug, Clone, Default)]
struct StepCoef {
    tau: f64,
    e: Vec<f64>,
    /// Weights of g₀, g₁, g₋ in z₁.
    a0: Vec<f64>,
    a1: Vec<f64>,
    am: Vec<f64>,
    /// Weights of u₀, u₁, u₋ (and g₀, g₁, g₋) in ∫u (∫g).
    w0: f64,
    w1: f64,
    wm: f64,
    /// Weights of u₀, u₁, u₋ (and g₀, g₁, g₋) in ∬u (∬g).
    v0: f64,
    v1: f64,
    vm: f64,
    /// Whether g₋ enters (quadratic form).
    quadratic: bool,
    /// G = Re(C_z diag(a₁) B_m), nm × nm: δ(t + τ) = δ* + G u(t + τ).
    g: Vec<f64>,
    /// Gᵀ (column b of G contiguous), for the column-wise accumulation of G s in the step.
    gt: Vec<f64>,
}

impl StepCoef {
    fn sized(m: usize, nm: usize) -> Self {
        let z = vec![0.0; 2 * m];
        Self {
            tau: f64::NAN,
            e: z.clone(),
            a0: z.clone(),
            a1: z.clone(),
            am: z,
            g: vec![0.0; nm * nm],
            gt: vec![0.0; nm * nm],
            ..Self::default()
        }
    }

    /// Fill for step τ and contact state `c`, linear or quadratic input (no allocation).
    #[inline(always)]
    fn fill<K: Kernels>(&mut self, tau: f64, c: &Contact, nm: usize, quadratic: bool) {
        self.tau = tau;
        self.quadratic = quadratic;
        let m = c.lam.len();
        // Four modes at a time where all four take the series branch of `phis` (every
        // regular and split step): `Phis4` does the operations of `phis` lane by
        // lane, so the weights have the same bits as from the mode-by-mode loop below, which
        // takes the rest (and any group with a longer argument).
        let mut i = 0;
        while i + 4 <= m {
            let mut x = Phis4::default();
            for l in 0..4 {
                let v = c.lam[i + l] * tau;
                (x.xr[l], x.xi[l]) = (v.re, v.im);
            }
            if (0..4).all(|l| x.xr[l] * x.xr[l] + x.xi[l] * x.xi[l] < PHI_SERIES_R2) {
                x.series();
                self.put4(m, i, &x, tau, quadratic);
            } else {
                for l in 0..4 {
                    self.fill_mode(c, m, i + l, tau, quadratic);
                }
            }
            i += 4;
        }
        for i in i..m {
            self.fill_mode(c, m, i, tau, quadratic);
        }
        let t2 = tau * tau;
        (self.v0, self.v1, self.vm) = if quadratic {
            (t2 * 10.0 / 24.0, t2 * 3.0 / 24.0, -t2 / 24.0)
        } else {
            (t2 / 3.0, t2 / 6.0, 0.0)
        };
        (self.w0, self.w1, self.wm) = if quadratic {
            (tau * 8.0 / 12.0, tau * 5.0 / 12.0, -tau / 12.0)
        } else {
            (0.5 * tau, 0.5 * tau, 0.0)
        };
        dot_rows::<K>(&c.pg, &self.a1, &mut self.g);
        debug_assert_eq!(self.g.len(), nm * nm);
        for a in 0..nm {
            for b in 0..nm {
                self.gt[b * nm + a] = self.g[a * nm + b];
            }
        }
    }

    /// The weights of mode i (module doc of [`StepCoef`]).
    #[inline(always)]
    fn fill_mode(&mut self, c: &Contact, m: usize, i: usize, tau: f64, quadratic: bool) {
        let [p0, p1, p2, p3, _] = phis(c.lam[i] * tau);
        put(&mut self.e, m, i, p0);
        let (a0, a1, am) = input_weights(quadratic, p1, p2, p3, tau);
        put(&mut self.a0, m, i, a0);
        put(&mut self.a1, m, i, a1);
        put(&mut self.am, m, i, am);
    }

    /// [`StepCoef::fill_mode`] for modes i … i + 3 from their φ-functions in `x`: the same
    /// operations on the real and the imaginary parts (the weights are complex φ's times real
    /// powers of τ), lane by lane.
    #[inline(always)]
    fn put4(&mut self, m: usize, i: usize, x: &Phis4, tau: f64, quadratic: bool) {
        for (part, off) in [(0usize, i), (1, m + i)] {
            let p = &x.p[part];
            self.e[off..off + 4].copy_from_slice(&p[0]);
            let [a0, a1, am] = weights4(quadratic, &p[1], &p[2], &p[3], tau);
            self.a0[off..off + 4].copy_from_slice(&a0);
            self.a1[off..off + 4].copy_from_slice(&a1);
            self.am[off..off + 4].copy_from_slice(&am);
        }
    }
}

/// [`weight_parts`] for four modes (one part of each).
#[inline(always)]
fn weights4(quadratic: bool, pa: &[f64; 4], pb: &[f64; 4], pc: &[f64; 4], s: f64) -> [[f64; 4]; 3] {
    let mut w = [[0.0; 4]; 3];
    for l in 0..4 {
        let v = weight_parts(quadratic, pa[l], pb[l], pc[l], s);
        for k in 0..3 {
            w[k][l] = v[k];
        }
    }
    w
}

/// φ₀ … φ₄ of four arguments x = xr + i·xi by the series branch of [`phis`], as four-lane
/// loops (vector code), each lane with exactly the operations of that function (a complex
/// product (a + ib)(c + id) = (ac − bd) + i(ad + bc), a real constant added to the real part),
/// so with the same bits. `p[0]` holds the real parts of φ₀ … φ₄, `p[1]` the imaginary parts.
#[derive(Default)]
struct Phis4 {
    xr: [f64; 4],
    xi: [f64; 4],
    p: [[[f64; 4]; 5]; 2],
}

impl Phis4 {
    /// p ← p·x + c on four lanes.
    #[inline(always)]
    fn horner_step(&self, pr: &mut [f64; 4], pi: &mut [f64; 4], c: f64) {
        for l in 0..4 {
            let (a, b) = (pr[l], pi[l]);
            pr[l] = (a * self.xr[l] - b * self.xi[l]) + c;
            pi[l] = a * self.xi[l] + b * self.xr[l];
        }
    }

    /// The 16-term Taylor series Σ cᵢ xⁱ by Horner from the highest term, as [`phis`]
    /// evaluates it.
    #[inline(always)]
    fn taylor(&self, coef: &[f64; 16]) -> ([f64; 4], [f64; 4]) {
        let mut pr = [coef[15]; 4];
        let mut pi = [0.0; 4];
        for &c in coef[..15].iter().rev() {
            self.horner_step(&mut pr, &mut pi, c);
        }
        (pr, pi)
    }

    /// Fill `p` with φ₀ … φ₄.
    #[inline(always)]
    fn series(&mut self) {
        const INV_FACT4: [f64; 16] = inverse_factorials(4);
        let (mut pr, mut pi) = self.taylor(&INV_FACT4);
        self.p[0][4] = pr;
        self.p[1][4] = pi;
        for (k, c) in [(3usize, 1.0 / 6.0), (2, 0.5), (1, 1.0), (0, 1.0)] {
            self.horner_step(&mut pr, &mut pi, c);
            self.p[0][k] = pr;
            self.p[1][k] = pi;
        }
    }
}

/// out = Σ_k w_k ⊙ v_k over the four (weight, vector) pairs, split vectors of m complex numbers
/// ([`cmul_sum`]): the state weights of [`MidCoef`] on (z₀, g₀, g₁, g₋).
#[inline(always)]
fn weigh4(out: &mut [f64], m: usize, w: [&[f64]; 4], v: [&[f64]; 4]) {
    let m2 = 2 * m;
    cmul_sum(
        out,
        m,
        [
            (&w[0][..m2], &v[0][..m2]),
            (&w[1][..m2], &v[1][..m2]),
            (&w[2][..m2], &v[2][..m2]),
            (&w[3][..m2], &v[3][..m2]),
        ],
    );
}

/// Dense-output coefficients at the middle of a regular step: the state at h = τ/2 from the
/// same input polynomial as the step ([`StepCoef`]), and the integrals of that polynomial over
/// [0, h], so that a grid point that falls there (an output spacing of 1.5 steps,
/// [`MAX_STEP_S`]) costs no step of its own (∫z and ∬z there follow from z(h) and the input
/// sums, [`integrals_from_state`]).
///
/// With ∫₀ʰ e^{(h−s)λ} sᵏ ds = k! h^{k+1} φ_{k+1}(hλ), the quadratic input
/// g(s) = g₀ + s (g₁ − g₋)/(2τ) + s² (g₁ − 2g₀ + g₋)/(2τ²) gives, for X_k = I_k (state) and, at
/// λ = 0, J_k (one integration more):
///
/// ```text
/// I_k = k! h^{k+1} φ_{k+1},   J_k = k! h^{k+2} φ_{k+2}
/// z(h) = φ₀ z₀ + w₀(I) g₀ + w₁(I) g₁ + w₋(I) g₋
/// quadratic: w₀ = X₀ − X₂/τ²,  w₁ = X₁/(2τ) + X₂/(2τ²),  w₋ = X₂/(2τ²) − X₁/(2τ)
/// linear:    w₀ = X₀ − X₁/τ,   w₁ = X₁/τ,                w₋ = 0
/// ```
///
/// The real weights w(I), w(J) at λ = 0 integrate u and g once and twice over [0, h]
/// (quadratic, h = τ/2: ∫₀ʰu = τ (22 u₀ + 4 u₁ − 2 u₋)/48). At h = τ these are the step's own
/// coefficients.
#[derive(Debug, Clone, Default)]
struct MidCoef {
    /// Weights of z₀, g₀, g₁, g₋ in z(h) (split, m each).
    e: Vec<f64>,
    b0: Vec<f64>,
    b1: Vec<f64>,
    bm: Vec<f64>,
    /// Weights of u₀, u₁, u₋ in ∫₀ʰu and in ∬₀ʰu (and of g₀, g₁, g₋ in ∫₀ʰg, ∬₀ʰg).
    w: [f64; 3],
    v: [f64; 3],
    /// h (s).
    h: f64,
}

impl MidCoef {
    /// The coefficients at h = τ/2 of a regular step τ in state `c` (built with the state).
    fn new(tau: f64, c: &Contact, quadratic: bool) -> Self {
        let m = c.lam.len();
        let h = 0.5 * tau;
        // (w₀, w₁, w₋) of the input polynomial for X₀, X₁, X₂.
        let weights = |x: [C64; 3]| -> [C64; 3] {
            if quadratic {
                [
                    x[0] - x[2] / (tau * tau),
                    x[1] / (2.0 * tau) + x[2] / (2.0 * tau * tau),
                    x[2] / (2.0 * tau * tau) - x[1] / (2.0 * tau),
                ]
            } else {
                [x[0] - x[1] / tau, x[1] / tau, C64::new(0.0, 0.0)]
            }
        };
        // [I, J] weights from φ₁..φ₄ of hλ: z(h) and, for λ = 0, ∫₀ʰ.
        let sets = |p: [C64; 5]| -> [[C64; 3]; 2] {
            let (h2, h3, h4) = (h * h, h * h * h, h * h * h * h);
            [
                weights([p[1] * h, p[2] * h2, p[3] * (2.0 * h3)]),
                weights([p[2] * h2, p[3] * h3, p[4] * (2.0 * h4)]),
            ]
        };
        let z = vec![0.0; 2 * m];
        let mut mc = Self {
            e: z.clone(),
            b0: z.clone(),
            b1: z.clone(),
            bm: z,
            h,
            ..Self::default()
        };
        for i in 0..m {
            let p = phis(c.lam[i] * h);
            let [wi, _] = sets(p);
            put(&mut mc.e, m, i, p[0]);
            for (v, w) in [&mut mc.b0, &mut mc.b1, &mut mc.bm].into_iter().zip(wi) {
                put(v, m, i, w);
            }
        }
        // λ = 0: φ_k = 1/k!; ∫u takes the state's weights (I), ∬u those of ∫z (J).
        let one = C64::new(1.0, 0.0);
        let p = [one, one, one * 0.5, one / 6.0, one / 24.0];
        let [wi, wj] = sets(p);
        mc.w = wi.map(|c| c.re);
        mc.v = wj.map(|c| c.re);
        mc
    }
}

/// One diagonalised contact state.
#[derive(Debug, Clone)]
struct Contact {
    key: Vec<u16>,
    k_frozen: Vec<f64>,
    lam: Vec<C64>,
    /// 1/λ (split, m).
    ilam: Vec<f64>,
    /// Re and Im of L₊ (m × 2m each): z = L₊ y.
    lre: Vec<f64>,
    lim: Vec<f64>,
    /// 2 V₊ (2m × m) as [`re_rows`]: y_r = dot(vyr_r, z).
    vyr: Vec<f64>,
    /// L₊,η̇ ĝ (split, m).
    bt: Vec<f64>,
    /// The speed terms through the translational DOF pairs of [`ModalModel::pairs`]
    /// (nt = 2 · pairs): rows of q_T and then q̇_T, the pairs' displacements and velocities
    /// (x, y per pair), as functions of the split z (2 nt × 2m, [`re_rows`] form). Their input
    /// is L₊,η̇ Φᵀ f with the physical speed forces f = −(Ω − Ω_r) G q̇ + (Ω² − Ω_r²) K_Ω q,
    /// on a pair f_x = m (2 Δω q̇_y + Δω² q_x), f_y = m (−2 Δω q̇_x + Δω² q_y); `ltre`,
    /// `ltim` are Re and Im of L₊,η̇ Φ_Tᵀ diag(m) (m × nt each), so that the input is
    /// lt · f/m. The same as the modal form r = −(Ω − Ω_r) Ĝ η̇ + (Ω² − Ω_r²) K̂_Ω η
    /// followed by L₊,η̇ r, in 2 nt · 2m + 2 m · nt instead of 2 m · 2m + 2 m · m products
    /// (1 680 instead of 2 400 for four planets). Empty at constant speed.
    sp: Vec<f64>,
    ltre: Vec<f64>,
    ltim: Vec<f64>,
    /// Output rows for real dot products with the split z ([`re_rows`]):
    /// C_z = 2 W V₊,η (nm × m), δ = Re(C_z z); ch = 2 hvibᵀ V₊,η (m), h_vib = Re(ch · z);
    /// oq, ov = 2 Φ V₊,η and 2 Φ V₊,η̇ (n × m), q = Re(oq z), q̇ = Re(ov z).
    czr: Vec<f64>,
    chr: Vec<f64>,
    oqr: Vec<f64>,
    ovr: Vec<f64>,
    /// B_m = L₊,η̇ Wᵀ (m × nm) by mesh column, each split (nm × 2m): B_m u = Σ_j u_j bmc_j.
    bmc: Vec<f64>,
    /// P_ab,i = C_z,ai B_m,ib as [`re_rows`] (nm² rows of 2m): G_ab = dot(P_ab, a₁).
    pg: Vec<f64>,
    /// Coefficients of the regular step, linear and quadratic input, and of its midpoint.
    reg: StepCoef,
    quad: StepCoef,
    mid_reg: MidCoef,
    mid_quad: MidCoef,
}

/// LU factors (partial pivoting) of the m × m complex pencil matrix Q(μ) = μ² I + μ D̃ + K̃
/// of [`build_contact`]'s inverse iteration, in split storage (real and imaginary parts in two
/// row-major arrays), so that the eliminations are plain loops over real arrays (nalgebra's
/// generic complex LU cost ≈ 3 instructions per flop here).
struct PencilLu {
    m: usize,
    re: Vec<f64>,
    im: Vec<f64>,
    piv: Vec<usize>,
}

impl PencilLu {
    /// Factor Q(μ) from K̃ and D̃ (real, m × m row-major). `None` if a pivot is zero.
    fn factor(kt: &[f64], dt: &[f64], m: usize, mu: C64) -> Option<Self> {
        let mu2 = mu * mu;
        let mut re: Vec<f64> = kt.iter().zip(dt).map(|(k, d)| k + mu.re * d).collect();
        let mut im: Vec<f64> = dt.iter().map(|d| mu.im * d).collect();
        for i in 0..m {
            re[i * m + i] += mu2.re;
            im[i * m + i] += mu2.im;
        }
        let mut piv = vec![0usize; m];
        for c in 0..m {
            let p = (c..m)
                .max_by(|&a, &b| {
                    let na = re[a * m + c] * re[a * m + c] + im[a * m + c] * im[a * m + c];
                    let nb = re[b * m + c] * re[b * m + c] + im[b * m + c] * im[b * m + c];
                    na.total_cmp(&nb)
                })
                .unwrap_or(c);
            piv[c] = p;
            if p != c {
                for k in 0..m {
                    re.swap(c * m + k, p * m + k);
                    im.swap(c * m + k, p * m + k);
                }
            }
            let (pr, pi) = (re[c * m + c], im[c * m + c]);
            let d = pr * pr + pi * pi;
            if d == 0.0 || !d.is_finite() {
                return None;
            }
            let (ir, ii) = (pr / d, -pi / d);
            let (top_re, rest_re) = re.split_at_mut((c + 1) * m);
            let (top_im, rest_im) = im.split_at_mut((c + 1) * m);
            let (prow_re, prow_im) = (&top_re[c * m..], &top_im[c * m..]);
            for (row_re, row_im) in rest_re.chunks_exact_mut(m).zip(rest_im.chunks_exact_mut(m)) {
                // l = a_rc / a_cc, stored in place of a_rc; row −= l · pivot row.
                let (ar, ai) = (row_re[c], row_im[c]);
                let (lr, li) = (ar * ir - ai * ii, ar * ii + ai * ir);
                row_re[c] = lr;
                row_im[c] = li;
                for k in c + 1..m {
                    let (br, bi) = (prow_re[k], prow_im[k]);
                    row_re[k] -= lr * br - li * bi;
                    row_im[k] -= lr * bi + li * br;
                }
            }
        }
        Some(Self { m, re, im, piv })
    }

    /// Solve Q(μ) x = b in place (x, b as complex vectors of m).
    fn solve(&self, x: &mut [C64]) {
        let m = self.m;
        for c in 0..m {
            x.swap(c, self.piv[c]);
        }
        for r in 1..m {
            let mut s = x[r];
            for k in 0..r {
                s -= C64::new(self.re[r * m + k], self.im[r * m + k]) * x[k];
            }
            x[r] = s;
        }
        for r in (0..m).rev() {
            let mut s = x[r];
            for k in r + 1..m {
                s -= C64::new(self.re[r * m + k], self.im[r * m + k]) * x[k];
            }
            x[r] = s / C64::new(self.re[r * m + r], self.im[r * m + r]);
        }
    }
}

/// Diagonalise the frozen system of one contact state (module doc).
fn build_contact(md: &ModalModel, key: &[u16], kf: &[f64], h: f64) -> Result<Contact> {
    let (m, nm, n) = (md.modes, md.meshes, md.ndof);
    let wr = md.omega_ref;
    let mut a = DMatrix::<f64>::zeros(2 * m, 2 * m);
    for i in 0..m {
        a[(i, m + i)] = 1.0;
        a[(m + i, m + i)] = -md.damping[i];
        a[(m + i, i)] = -md.omega[i] * md.omega[i];
        for k in 0..m {
            a[(m + i, m + k)] -= wr * md.gyro[i * m + k];
            a[(m + i, k)] += wr * wr * md.centripetal[i * m + k];
        }
    }
    for j in 0..nm {
        let dk = kf[j] - md.k_mean[j];
        let w = &md.w[j * m..(j + 1) * m];
        for i in 0..m {
            for k in 0..m {
                a[(m + i, k)] -= dk * w[i] * w[k];
            }
        }
    }
    let fail = |why: String| {
        Error::Numerical(format!(
            "exponential integrator: contact state {key:?}: {why}; use integrator = \"dopri5\""
        ))
    };
    let ev = a.complex_eigenvalues();
    let mut lam: Vec<C64> = ev.iter().cloned().filter(|l| l.im > 0.0).collect();
    if lam.len() != m || ev.iter().any(|l| !(l.re.is_finite() && l.im.is_finite())) {
        return Err(fail(format!(
            "expected {m} under-damped mode pairs, found {} (of {} eigenvalues)",
            lam.len(),
            2 * m
        )));
    }
    lam.sort_by(|x, y| x.im.total_cmp(&y.im));
    // Right eigenvectors by inverse iteration at the computed eigenvalues, on the quadratic
    // pencil rather than on A: A = [0 I; −K̃ −D̃], so A (x, λx) = λ (x, λx) exactly when
    // Q(λ) x = (λ² I + λ D̃ + K̃) x = 0, and each iteration factors an m × m matrix instead of a
    // 2m × 2m one (8× fewer operations; the diagonalisation of a contact state is then
    // dominated by the Schur form and V⁻¹).
    let anorm = a.norm();
    // K̃ and D̃ (real, row-major), the pencil Q(λ) = λ² I + λ D̃ + K̃.
    let kt: Vec<f64> = (0..m * m).map(|ik| -a[(m + ik / m, ik % m)]).collect();
    let dt: Vec<f64> = (0..m * m).map(|ik| -a[(m + ik / m, m + ik % m)]).collect();
    let mut vplus = DMatrix::<C64>::zeros(2 * m, m);
    // A repeated eigenvalue (e.g. the planet modes of N ≥ 5 equally spaced planets) has an
    // eigenspace, not a vector: the members of a cluster (relative distance < 1e-7) are made
    // orthogonal to the ones found before them (for one λ, (x, λx) ⊥ (x', λx') iff x ⊥ x').
    let mut found: Vec<Vec<C64>> = Vec::with_capacity(m);
    let norm = |v: &[C64]| v.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
    for (c, &l) in lam.iter().enumerate() {
        let mu = l * (1.0 + 1e-11);
        let lu = PencilLu::factor(&kt, &dt, m, mu)
            .ok_or_else(|| fail("singular shifted matrix".into()))?;
        let cluster: Vec<usize> = (0..c)
            .filter(|&p| (lam[p] - l).norm() < 1e-7 * l.norm())
            .collect();
        let mut x: Vec<C64> = (0..m)
            .map(|i| {
                let a = (i * (c + 3)) as f64;
                C64::new(1.0 + 0.1 * (0.7 * a).sin(), 0.3 * (1.3 * a).cos())
            })
            .collect();
        for _ in 0..3 {
            lu.solve(&mut x);
            if !x.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
                return Err(fail("singular shifted matrix".into()));
            }
            for &p in &cluster {
                let v = &found[p];
                // x −= v (v^H x).
                let proj: C64 = v.iter().zip(&x).map(|(a, b)| a.conj() * b).sum();
                for (xi, vi) in x.iter_mut().zip(v) {
                    *xi -= vi * proj;
                }
            }
            let s = norm(&x);
            x.iter_mut().for_each(|v| *v /= s);
        }
        let full: Vec<C64> = (0..2 * m)
            .map(|i| if i < m { x[i] } else { x[i - m] * l })
            .collect();
        let s = norm(&full);
        // ‖A v − λ v‖ for v = (x, λx)/s is ‖Q(λ) x‖/s (the first block row cancels), an m × m
        // product instead of a 2m × 2m one.
        let qx: Vec<C64> = (0..m)
            .map(|i| {
                let row = i * m..(i + 1) * m;
                let (kx, dx) = kt[row.clone()].iter().zip(&dt[row]).zip(&x).fold(
                    (C64::new(0.0, 0.0), C64::new(0.0, 0.0)),
                    |(kx, dx), ((k, d), xv)| (kx + xv * *k, dx + xv * *d),
                );
                kx + dx * l + x[i] * (l * l)
            })
            .collect();
        let res = norm(&qx) / s / anorm;
        let limit = if cluster.is_empty() { 1e-9 } else { 1e-6 };
        if res.is_nan() || res >= limit {
            return Err(fail(format!("eigenvector residual {res:e} at λ = {l}")));
        }
        for i in 0..2 * m {
            vplus[(i, c)] = full[i] / s;
        }
        found.push(x);
    }
    // y = 2 Re(V₊ z) = R [Re z; Im z] with the real R = [2 Re V₊, −2 Im V₊], so the rows of
    // R⁻¹ give L₊ = R⁻¹[..m] + i R⁻¹[m..], the first m rows of V⁻¹ for V = [V₊, V̄₊], at a
    // quarter of the operations of the complex 2m × 2m inverse (gearsynth ≤ 0.11 inverted V).
    let rmat = DMatrix::<f64>::from_fn(2 * m, 2 * m, |i, k| {
        if k < m {
            2.0 * vplus[(i, k)].re
        } else {
            -2.0 * vplus[(i, k - m)].im
        }
    });
    let rinv = rmat
        .clone()
        .try_inverse()
        .ok_or_else(|| fail("eigenvector matrix is singular".into()))?;
    // Conditioning: a probe vector p sent through R and back through R⁻¹ (two matrix–vector
    // products instead of the full R⁻¹ R, 2m times the work; an ill-conditioned V fails both).
    let probe = nalgebra::DVector::<f64>::from_fn(2 * m, |i, _| (0.37 * i as f64 + 0.2).cos());
    let amax = |v: &nalgebra::DVector<f64>| v.amax();
    let id_err = amax(&(&rinv * (&rmat * &probe) - &probe)) / amax(&probe);
    if id_err.is_nan() || id_err >= 1e-7 {
        return Err(fail(format!(
            "eigenvector matrix is ill-conditioned (probe error of V⁻¹ V: {id_err:e})"
        )));
    }
    let l: Vec<C64> = (0..m)
        .flat_map(|i| (0..2 * m).map(move |k| (i, k)))
        .map(|(i, k)| C64::new(rinv[(i, k)], rinv[(m + i, k)]))
        .collect();
    let vy: Vec<C64> = (0..2 * m)
        .flat_map(|r| (0..m).map(move |c| (r, c)))
        .map(|(r, c)| vplus[(r, c)] * 2.0)
        .collect();
    let lv: Vec<C64> = (0..m)
        .flat_map(|i| (0..m).map(move |k| (i, k)))
        .map(|(i, k)| l[i * 2 * m + m + k])
        .collect();
    let mut bm = vec![C64::new(0.0, 0.0); m * nm];
    let mut bt = vec![C64::new(0.0, 0.0); m];
    for i in 0..m {
        for k in 0..m {
            let lik = lv[i * m + k];
            for j in 0..nm {
                bm[i * nm + j] += lik * md.w[j * m + k];
            }
            bt[i] += lik * md.load[k];
        }
    }
    let mut cz = vec![C64::new(0.0, 0.0); nm * m];
    let mut ch = vec![C64::new(0.0, 0.0); m];
    for c in 0..m {
        for k in 0..m {
            let v = vy[k * m + c];
            for j in 0..nm {
                cz[j * m + c] += v * md.w[j * m + k];
            }
            ch[c] += v * md.hvib[k];
        }
    }
    let mut oq = vec![C64::new(0.0, 0.0); n * m];
    let mut ov = vec![C64::new(0.0, 0.0); n * m];
    for d in 0..n {
        for c in 0..m {
            let (mut sq, mut sv) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
            for k in 0..m {
                let p = md.phi[d * m + k];
                sq += vy[k * m + c] * p;
                sv += vy[(m + k) * m + c] * p;
            }
            oq[d * m + c] = sq;
            ov[d * m + c] = sv;
        }
    }
    let bmc: Vec<f64> = (0..nm)
        .flat_map(|j| split(&(0..m).map(|i| bm[i * nm + j]).collect::<Vec<_>>()))
        .collect();
    let pg: Vec<C64> = (0..nm * nm)
        .flat_map(|ab| (0..m).map(move |i| (ab / nm, ab % nm, i)))
        .map(|(a, b, i)| cz[a * m + i] * bm[i * nm + b])
        .collect();
    let mut c = Contact {
        key: key.to_vec(),
        k_frozen: kf.to_vec(),
        ilam: split(&lam.iter().map(|l| l.inv()).collect::<Vec<_>>()),
        lam,
        lre: l.iter().map(|v| v.re).collect(),
        lim: l.iter().map(|v| v.im).collect(),
        vyr: re_rows(&vy, m),
        bt: split(&bt),
        sp: Vec::new(),
        ltre: Vec::new(),
        ltim: Vec::new(),
        czr: re_rows(&cz, m),
        chr: re_rows(&ch, m),
        oqr: re_rows(&oq, m),
        ovr: re_rows(&ov, m),
        bmc,
        pg: re_rows(&pg, m),
        reg: StepCoef::sized(m, nm),
        quad: StepCoef::sized(m, nm),
        mid_reg: MidCoef::default(),
        mid_quad: MidCoef::default(),
    };
    if !md.constant_speed {
        // Rows of q_T, then q̇_T: the pairs' rows of oq and ov.
        let dofs: Vec<usize> = md.pairs.iter().flat_map(|&(x, y, _)| [x, y]).collect();
        let nt = dofs.len();
        let rows = |o: &[C64]| -> Vec<C64> {
            dofs.iter()
                .flat_map(|&d| o[d * m..(d + 1) * m].iter().copied())
                .collect()
        };
        let mut sp = re_rows(&rows(&oq), m);
        sp.extend(re_rows(&rows(&ov), m));
        c.sp = sp;
        // L₊,η̇ Φ_Tᵀ diag(m).
        let mass: Vec<f64> = md.pairs.iter().flat_map(|&(_, _, w)| [w, w]).collect();
        let mut lt = vec![C64::new(0.0, 0.0); m * nt];
        for i in 0..m {
            for (t, &d) in dofs.iter().enumerate() {
                let mut acc = C64::new(0.0, 0.0);
                for k in 0..m {
                    acc += lv[i * m + k] * md.phi[d * m + k];
                }
                lt[i * nt + t] = acc * mass[t];
            }
        }
        c.ltre = lt.iter().map(|v| v.re).collect();
        c.ltim = lt.iter().map(|v| v.im).collect();
    }
    let mut reg = StepCoef::sized(m, nm);
    reg.fill::<Portable>(h, &c, nm, false);
    let mut quad = StepCoef::sized(m, nm);
    quad.fill::<Portable>(h, &c, nm, true);
    c.reg = reg;
    c.quad = quad;
    c.mid_reg = MidCoef::new(h, &c, false);
    c.mid_quad = MidCoef::new(h, &c, true);
    Ok(c)
}

/// Diagonalised contact states kept per thread across integrations, at most this many.
const STATE_CACHE_LEN: usize = 96;

/// One cached contact state and what it was built from.
struct CachedState {
    /// [`fingerprint`] of the model.
    model: u64,
    /// Bits of the regular step length.
    step: u64,
    key: Vec<u16>,
    /// Bits of the frozen stiffnesses.
    k_frozen: Vec<u64>,
    state: Contact,
}

thread_local! {
    /// Cached contact states, oldest first. A faulted run and its healthy twin share their
    /// gearbox, operating point and grid, so the twin finds the healthy states of the run here
    /// (≈ 1 ms each, 12 for the paper's gearbox).
    static STATE_CACHE: RefCell<Vec<CachedState>> = const { RefCell::new(Vec::new()) };
}

/// Fingerprint of everything in the modal model that [`build_contact`] reads.
fn fingerprint(md: &ModalModel) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (md.ndof, md.modes, md.meshes, md.constant_speed).hash(&mut h);
    for v in [
        &md.phi,
        &md.mass,
        &md.omega,
        &md.damping,
        &md.w,
        &md.k_mean,
        &md.load,
        &md.gyro,
        &md.centripetal,
        &md.hvib,
    ] {
        v.len().hash(&mut h);
        for x in v.iter() {
            x.to_bits().hash(&mut h);
        }
    }
    for &(x, y, w) in &md.pairs {
        (x, y, w.to_bits()).hash(&mut h);
    }
    md.omega_ref.to_bits().hash(&mut h);
    h.finish()
}

/// Empty this thread's cache of contact states. Results do not depend on the cache (a state is
/// a pure function of its model and key); this is for benchmarks that measure a run as a
/// dataset meets it, whose model is new, so that every state is diagonalised again.
pub fn clear_state_cache() {
    STATE_CACHE.with(|c| c.borrow_mut().clear());
}

/// The state of `key` from this thread's cache, or built ([`build_contact`], a pure function
/// of its inputs, so a cached state is the same bits as a new one) and cached.
fn cached_contact(md: &ModalModel, fp: u64, key: &[u16], kf: &[f64], h: f64) -> Result<Contact> {
    let kb: Vec<u64> = kf.iter().map(|x| x.to_bits()).collect();
    let hit = STATE_CACHE.with(|c| {
        c.borrow()
            .iter()
            .find(|e| e.model == fp && e.step == h.to_bits() && e.key == key && e.k_frozen == kb)
            .map(|e| e.state.clone())
    });
    if let Some(c) = hit {
        return Ok(c);
    }
    let c = build_contact(md, key, kf, h)?;
    STATE_CACHE.with(|cache| {
        let mut cache = cache.borrow_mut();
        if cache.len() >= STATE_CACHE_LEN {
            cache.remove(0);
        }
        cache.push(CachedState {
            model: fp,
            step: h.to_bits(),
            key: key.to_vec(),
            k_frozen: kb,
            state: c.clone(),
        });
    });
    Ok(c)
}

/// Largest row-sum norm ‖G diag(Δk)‖∞ for which [`solve_neumann`] sums the series (at most
/// 7 terms to reach [`NEUMANN_TOL`]); above it the mesh system is eliminated ([`solve_dense`]).
const NEUMANN_MAX_NORM: f64 = 0.05;

/// Where [`solve_neumann`] stops: a truncation error of at most 1e-9 ‖x‖∞ in the mesh
/// deflections. It is a tolerance of the implicit mesh solve, like a Newton tolerance: the
/// mesh force it perturbs, u = s − Δk δ, moves by at most (Δk/k) · 1e-9 ≲ 1e-10 of itself,
/// 1e-6 of the integrator's own in-band error (≈ 1e-3) and below the float32 resolution
/// (6e-8) of every stored series. Until gearsynth 0.13.0 it was 1e-16 (elimination's answer
/// to rounding; 6.4 matrix–vector products a step on average on benchmark-v1), in 0.14.0 1e-12:
/// the dataset path's instructions fell by 1.3 % at 1e-12 (callgrind, `sim_profile 2 … band
/// constant` minus `1 …`, 7.757e8 → 7.657e8 with this module's other changes of the same
/// commit) and by another 1.8 % at 1e-9 (gearsynth 0.15.0, 6.532e8 → 6.417e8; 1e-10 gave
/// 6.458e8), with ‖G diag(Δk)‖∞ of 1e-3 to 1e-2 in most steps (see [`solve_dense`]) one or
/// two products fewer. The accuracy contract's nine cases did not move in their three digits.
const NEUMANN_TOL: f64 = 1e-9;

/// Solve the mesh system (I + A) δ = x, A = G diag(Δk), by its Neumann series
/// δ = Σ_{i≥0} (−A)ⁱ x, summed as the fixed-point iteration δ ← x − A δ from δ = x.
///
/// `gt` holds the columns of G (nm × nm), `dk` the stiffness offsets Δk_j = k_j − k̂_j (N/m),
/// `x` the right-hand side, nm deflections (m), overwritten with δ. With ρ = ‖A‖∞ (row sums
/// of |A|) the truncation error after t steps is at most ρ^{t+1}/(1 − ρ) ‖x‖∞; t is the
/// smallest count
/// that makes it ≤ [`NEUMANN_TOL`] ‖x‖∞. Each step is a matrix–vector product whose additions
/// form a short tree, so the integrator step's chain of dependent operations is much
/// shorter than with elimination and its sixteen dependent divisions and row updates
/// (module doc, "The mesh solve"). Returns false, leaving `x` untouched, for
/// ρ > [`NEUMANN_MAX_NORM`], a non-finite ρ or a mesh count without a fixed-size path.
#[inline(always)]
fn solve_neumann(gt: &[f64], dk: &[f64], x: &mut [f64], n: usize) -> bool {
    match n {
        6 => neumann_fixed::<6>(gt, dk, x),
        8 => neumann_fixed::<8>(gt, dk, x),
        10 => neumann_fixed::<10>(gt, dk, x),
        12 => neumann_fixed::<12>(gt, dk, x),
        _ => false,
    }
}

/// [`solve_neumann`] for N meshes (a compile-time size, so every loop is unrolled or a
/// fixed-length vector loop).
#[inline(always)]
fn neumann_fixed<const N: usize>(gt: &[f64], dk: &[f64], x: &mut [f64]) -> bool {
    // Columns of A = G diag(Δk), and the row sums of |A|.
    let mut a = [[0.0f64; N]; N];
    let mut rows = [0.0f64; N];
    for b in 0..N {
        let col = &gt[b * N..(b + 1) * N];
        for i in 0..N {
            a[b][i] = col[i] * dk[b];
            rows[i] += a[b][i].abs();
        }
    }
    // (`<=` is false for NaN, which `f64::max` would drop.)
    if !rows.iter().all(|&v| v <= NEUMANN_MAX_NORM) {
        return false;
    }
    let rho = rows.iter().fold(0.0f64, |m, &v| m.max(v));
    // Smallest t with ρ^{t+1} ≤ NEUMANN_TOL (1 − ρ).
    let (mut steps, mut bound) = (1, rho * rho);
    while bound > NEUMANN_TOL * (1.0 - rho) {
        bound *= rho;
        steps += 1;
    }
    let mut x0 = [0.0f64; N];
    x0.copy_from_slice(&x[..N]);
    let mut y = x0;
    for _ in 0..steps {
        // A y with four partial sums over the columns.
        let mut acc = [[0.0f64; N]; 4];
        for b in 0..N {
            let w = y[b];
            let q = &mut acc[b % 4];
            for i in 0..N {
                q[i] += a[b][i] * w;
            }
        }
        for i in 0..N {
            y[i] = x0[i] - ((acc[0][i] + acc[1][i]) + (acc[2][i] + acc[3][i]));
        }
    }
    x[..N].copy_from_slice(&y);
    true
}

/// Solve the dense n × n system A x = b in place (A is destroyed, x in b). Returns false when
/// a pivot vanishes.
///
/// The mesh system of a step is I + G diag(Δk) with ‖G diag(Δk)‖ of order (ω τ)² Δk/k ≪ 1
/// (row-sum norm on the quickstart recipe, 2026-12-24: below 1e-3 in 13 % of the steps,
/// 1e-3 to 1e-2 in 86 %, 1e-2 to 1e-1 in 0.5 %), so it is strongly diagonally dominant and
/// needs no pivoting. Since gearsynth 0.13 a step solves it by its Neumann series
/// ([`solve_neumann`]) and comes here only where that converges slowly (‖G diag(Δk)‖∞ above
/// [`NEUMANN_MAX_NORM`]: no step of the quickstart's 2.5 M or benchmark-v1's 3.1 M) or the
/// mesh count has no fixed-size path. The mesh counts of 3 to 6 planets (6, 8, 10, 12) are
/// eliminated without row exchanges on a fixed-size stack copy that the compiler unrolls,
/// and any other size, or a matrix with a pivot below 1/2 in magnitude, goes to
/// [`solve_general`] (partial pivoting).
#[inline(always)]
fn solve_dense(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    let done = match n {
        6 => solve_fixed::<6, 36>(a, b),
        8 => solve_fixed::<8, 64>(a, b),
        10 => solve_fixed::<10, 100>(a, b),
        12 => solve_fixed::<12, 144>(a, b),
        _ => false,
    };
    done || solve_general(a, b, n)
}

/// Gaussian elimination without row exchanges on a stack copy of compile-time size N
/// (NN = N²), for a near-identity matrix. Leaves `a` and `b` untouched and returns false when
/// a pivot is not finite or is below 1/2 in magnitude (so the caller can pivot).
#[inline(always)]
fn solve_fixed<const N: usize, const NN: usize>(a: &[f64], b: &mut [f64]) -> bool {
    let mut m = [[0.0f64; N]; N];
    for (row, src) in m.iter_mut().zip(a[..NN].chunks_exact(N)) {
        row.copy_from_slice(src);
    }
    let mut x = [0.0f64; N];
    x.copy_from_slice(&b[..N]);
    for col in 0..N {
        let p = m[col][col];
        if !p.is_finite() || p.abs() < 0.5 {
            return false;
        }
        let inv = 1.0 / p;
        let pivot_row = m[col];
        let xc = x[col];
        for r in col + 1..N {
            let f = m[r][col] * inv;
            // Whole rows, a fixed-length loop the compiler vectorises: the entries left of
            // `col` of rows below are never read again, so updating them changes nothing.
            for k in 0..N {
                m[r][k] -= f * pivot_row[k];
            }
            x[r] -= f * xc;
        }
    }
    for col in (0..N).rev() {
        let mut s = x[col];
        for k in col + 1..N {
            s -= m[col][k] * x[k];
        }
        x[col] = s / m[col][col];
    }
    b[..N].copy_from_slice(&x);
    true
}

/// Gaussian elimination with partial pivoting on an n × n row-major matrix.
fn solve_general(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if a[r * n + col].abs() > a[piv * n + col].abs() {
                piv = r;
            }
        }
        if a[piv * n + col] == 0.0 || !a[piv * n + col].is_finite() {
            return false;
        }
        if piv != col {
            for k in 0..n {
                a.swap(col * n + k, piv * n + k);
            }
            b.swap(col, piv);
        }
        let inv = 1.0 / a[col * n + col];
        for r in col + 1..n {
            let f = a[r * n + col] * inv;
            for k in col..n {
                a[r * n + k] -= f * a[col * n + k];
            }
            b[r] -= f * b[col];
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for k in col + 1..n {
            s -= a[col * n + k] * b[k];
        }
        b[col] = s / a[col * n + col];
    }
    true
}

/// The exponential integrator with its work buffers and contact-state cache.
#[derive(Debug, Clone, Default)]
pub struct ExpIntegrator {
    states: Vec<Contact>,
    /// Per state, the transitions met from it: (index of the next state, its rotation
    /// matrix, [`transition`]).
    trans: Vec<Vec<(usize, Vec<f64>)>>,
    cur: usize,
    /// Modal coordinates z, the step's predictor z*, the inputs g(t), g(t − τ), g(t + τ) and
    /// the mesh part of g(t + τ): split complex vectors of m ([`split`]).
    z: Vec<f64>,
    zs: Vec<f64>,
    g0: Vec<f64>,
    gm: Vec<f64>,
    gk: Vec<f64>,
    bu: Vec<f64>,
    u0: Vec<f64>,
    u1: Vec<f64>,
    um: Vec<f64>,
    k: Vec<f64>,
    e: Vec<f64>,
    s: Vec<f64>,
    dk: Vec<f64>,
    delta: Vec<f64>,
    amat: Vec<f64>,
    y: Vec<f64>,
    /// Work vector of nm for rows of dot products ([`dot_rows`]).
    wa: Vec<f64>,
    /// Speed forces f/m of the translational pairs (`Contact::sp`) at the last two times
    /// they were evaluated, t_e and t_e − Δ_e (nt, module doc): every [`SPEED_STRIDE`]-th
    /// lattice point and every contact change.
    r: Vec<f64>,
    r_prev: Vec<f64>,
    /// q_T and q̇_T of the pairs at t_e (2 nt).
    sq: Vec<f64>,
    /// Their part of the input, L₊,η̇ Φᵀ f, at t_e and t_e − Δ_e, and extrapolated to the end of
    /// the current step (split, m).
    gs0: Vec<f64>,
    gsp: Vec<f64>,
    gse: Vec<f64>,
    /// t_e and Δ_e (s).
    t_speed: f64,
    dt_speed: f64,
    impulse: Vec<f64>,
    with_impulse: bool,
    /// The state carries displacement integrals Q_d = ∫ (q_d − q_d(t0)) dt after the impulses
    /// (y0 of length 3n + nm); `qint` holds them (n), `q0` the reference q(t0).
    with_integrals: bool,
    qint: Vec<f64>,
    q0: Vec<f64>,
    /// With the integrals also the impulse integrals K_j = ∫ (J_j − F_ref,j t) dt (nm) and
    /// their reference forces F_ref ([`Integrator::select_integrals`]).
    kint: Vec<f64>,
    fref: Vec<f64>,
    /// `impulse`, `qint` and `kint` hold J, Q and K at the entry time t_s of the current
    /// contact state; since then the modal input integrals G₁ = ∫g and G₂ = ∬g (`g1s`, `g2s`,
    /// split, m) and the per-mesh sums U₁ = Σ ∫u, U₂ = Σ (τ U₁ + ∬u) accumulate over the
    /// steps, and [`ExpIntegrator::integrals_at`] turns them into S₁ = ∫z, S₂ = ∬z (`s1`, `s2`,
    /// module doc) and projects those only where they are read (grid points, contact changes)
    /// instead of every step.
    g1s: Vec<f64>,
    g2s: Vec<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
    /// z at t_s (the state's entry), for S₁ and S₂ from G₁, G₂.
    zst: Vec<f64>,
    u1s: Vec<f64>,
    u2s: Vec<f64>,
    /// z, G₁, G₂, U₁ and U₂ at the middle of the last step, when a grid point lies there
    /// ([`MidCoef`]); [`ExpIntegrator::emit_mid`] reports them.
    zh: Vec<f64>,
    g1h: Vec<f64>,
    g2h: Vec<f64>,
    u1h: Vec<f64>,
    u2h: Vec<f64>,
    t_s: f64,
    /// Time of the current state z.
    t_now: f64,
    /// DOFs whose integral is wanted ([`Integrator::select_integrals`]; `None`: all) and their
    /// list for the current call.
    int_select: Option<Vec<usize>>,
    int_list: Vec<usize>,
    /// The same for the meshes whose K (and so J, which only K reads when the integrals are
    /// carried) is wanted.
    k_select: Option<Vec<usize>>,
    k_list: Vec<usize>,
    yout: Vec<f64>,
    key: Vec<u16>,
    kf: Vec<f64>,
    scratch: StepCoef,
    /// The previous step had the regular length and lies in the current contact state, so
    /// g₋ and u₋ are valid and the quadratic input form applies.
    hist: bool,
    /// DOFs whose displacement is reported (all when empty), see
    /// [`Integrator::select_outputs`].
    out_dofs: Vec<usize>,
    /// Velocities are not reported (left at zero).
    no_velocity: bool,
    /// [`fingerprint`] of the model of the current call.
    fingerprint: u64,
}

/// Size of a const-generic dimension: `C` when it is not 0, else the run-time `n`. The step is
/// compiled for the model sizes of 3 to 6 planets (all loop counts known, so unrolled and
/// vectorised) and once for any size (`C` = 0); all compute the same operations in the same
/// order, so they give the same bits.
#[inline(always)]
const fn dim<const C: usize>(n: usize) -> usize {
    if C > 0 {
        C
    } else {
        n
    }
}

impl ExpIntegrator {
    /// A new integrator (buffers are sized on the first call).
    pub fn new() -> Self {
        Self::default()
    }

    fn size(&mut self, md: &ModalModel) {
        let (m, nm, n) = (md.modes, md.meshes, md.ndof);
        for v in [
            &mut self.z,
            &mut self.zs,
            &mut self.g0,
            &mut self.gm,
            &mut self.gk,
            &mut self.bu,
            &mut self.g1s,
            &mut self.y,
            &mut self.gs0,
            &mut self.gsp,
            &mut self.gse,
            &mut self.zh,
            &mut self.g1h,
            &mut self.g2h,
            &mut self.zst,
        ] {
            *v = vec![0.0; 2 * m];
        }
        for v in [
            &mut self.u0,
            &mut self.u1,
            &mut self.um,
            &mut self.k,
            &mut self.e,
            &mut self.s,
            &mut self.dk,
            &mut self.delta,
            &mut self.impulse,
            &mut self.kf,
            &mut self.u1h,
            &mut self.u2h,
        ] {
            *v = vec![0.0; nm];
        }
        self.amat = vec![0.0; nm * nm];
        self.wa = vec![0.0; nm];
        let nt = 2 * md.pairs.len();
        self.r = vec![0.0; nt];
        self.r_prev = vec![0.0; nt];
        self.sq = vec![0.0; 2 * nt];
        self.yout = vec![0.0; 3 * n + 2 * nm];
        self.qint = vec![0.0; n];
        self.q0 = vec![0.0; n];
        self.kint = vec![0.0; nm];
        // `fref` is the caller's (select_integrals): its length is checked against nm below.
        self.g2s = vec![0.0; 2 * m];
        self.s1 = vec![0.0; 2 * m];
        self.s2 = vec![0.0; 2 * m];
        self.u1s = vec![0.0; nm];
        self.u2s = vec![0.0; nm];
        self.key = vec![0; nm];
        self.scratch = StepCoef::sized(m, nm);
        self.states.clear();
        self.trans.clear();
    }

    /// Enter the contact state of the segment after t: rotate the modal coordinates into it
    /// (from the state being left by its [`transition`] matrix; at the first entry from y,
    /// the state (η, η̇) at t) and recompute the input at t on the new pieces.
    fn enter<S: ContactSystem + ?Sized, K: Kernels>(
        &mut self,
        sys: &mut S,
        t: f64,
        t_next_break: Option<f64>,
        h: f64,
    ) -> Result<()> {
        let t_mid = match t_next_break {
            Some(b) => 0.5 * (t + b),
            None => t + 0.5 * h,
        };
        if self.with_impulse && self.cur < self.states.len() {
            // J, Q and K at t in the state being left, the new state's starting values.
            self.integrals_at::<K>(t, Fold::State);
        }
        let old = (self.cur < self.states.len()).then_some(self.cur);
        sys.select_contact(t_mid, &mut self.key, &mut self.kf);
        let md = sys.modal();
        let m = md.modes;
        // The next state: among those already entered from the old one first (one or two).
        let known = old.and_then(|o| {
            self.trans[o]
                .iter()
                .position(|(i, _)| self.states[*i].key == self.key)
        });
        let idx = match known {
            Some(p) => self.trans[old.expect("known implies old")][p].0,
            None => match self.states.iter().position(|c| c.key == self.key) {
                Some(i) => i,
                None => {
                    let c = cached_contact(md, self.fingerprint, &self.key, &self.kf, h)?;
                    self.states.push(c);
                    self.trans.push(Vec::new());
                    self.states.len() - 1
                }
            },
        };
        match old {
            Some(o) => {
                let p = match known {
                    Some(p) => p,
                    None => {
                        let t = transition(&self.states[o], &self.states[idx], m);
                        self.trans[o].push((idx, t));
                        self.trans[o].len() - 1
                    }
                };
                // z ← T z, through y as the scratch vector.
                let t = &self.trans[o][p].1;
                dot_rows::<K>(&t[..4 * m * m], &self.z, &mut self.y);
                self.z.copy_from_slice(&self.y);
            }
            None => {
                let c = &self.states[idx];
                let (zr, zi) = self.z.split_at_mut(m);
                dot_rows::<K>(&c.lre[..2 * m * m], &self.y, zr);
                dot_rows::<K>(&c.lim[..2 * m * m], &self.y, zi);
            }
        }
        self.cur = idx;
        self.hist = false;
        self.zst.copy_from_slice(&self.z);
        self.input_at::<S, K>(sys, t);
        Ok(())
    }

    /// u(t) and g(t) of the current state from z (and r from y) at t.
    fn input_at<S: ContactSystem + ?Sized, K: Kernels>(&mut self, sys: &mut S, t: f64) {
        let (m, nm, constant) = {
            let md = sys.modal();
            (md.modes, md.meshes, md.constant_speed)
        };
        let c = &self.states[self.cur];
        let hv = K::dot(&c.chr, &self.z);
        let torque = sys.torque(t);
        sys.mesh_state(t, hv, &mut self.k, &mut self.e);
        let dz = &mut self.wa[..nm];
        dot_rows::<K>(&c.czr[..2 * m * nm], &self.z, dz);
        for j in 0..nm {
            self.u0[j] = -(self.k[j] - c.k_frozen[j]) * dz[j] + self.k[j] * self.e[j];
        }
        for (g, b) in self.g0.iter_mut().zip(&c.bt) {
            *g = b * torque;
        }
        if !constant {
            // The speed part in this state's coordinates, now and one step back.
            let nt = self.r.len();
            let (ltre, ltim) = (&c.ltre[..m * nt], &c.ltim[..m * nt]);
            let (g0r, g0i) = self.gs0.split_at_mut(m);
            dot_rows::<K>(ltre, &self.r, g0r);
            dot_rows::<K>(ltim, &self.r, g0i);
            let (gpr, gpi) = self.gsp.split_at_mut(m);
            dot_rows::<K>(ltre, &self.r_prev, gpr);
            dot_rows::<K>(ltim, &self.r_prev, gpi);
            for (g, v) in self.g0.iter_mut().zip(&self.gs0) {
                *g += v;
            }
        }
        axpy_cols::<K>(&mut self.g0, &self.u0[..nm], &c.bmc[..2 * m * nm]);
    }

    /// Speed forces f/m of the translational pairs (`Contact::sp`) at t from y (q = Φ η,
    /// q̇ = Φ η̇), into `self.r`.
    #[inline(always)]
    fn speed_terms<K: Kernels>(&mut self, md: &ModalModel, om: f64) {
        let m = md.modes;
        let (eta, deta) = self.y.split_at(m);
        let nt = self.r.len();
        let (qt, qdt) = self.sq.split_at_mut(nt);
        for (p, &(x, y, _)) in md.pairs.iter().enumerate() {
            for (t, d) in [(2 * p, x), (2 * p + 1, y)] {
                let row = &md.phi[d * m..(d + 1) * m];
                qt[t] = K::dot(row, eta);
                qdt[t] = K::dot(row, deta);
            }
        }
        speed_forces(
            om - md.omega_ref,
            om * om - md.omega_ref * md.omega_ref,
            qt,
            qdt,
            &mut self.r,
        );
    }

    /// One step of length τ to t1 (module doc). `regular` uses the cached coefficients of the
    /// state, quadratic in the input when the previous step allows it ([`StepCoef`]); `mid`
    /// (regular steps only) also leaves the state and the sums at the middle of the step in
    /// `zh` … `u2h` ([`MidCoef`]). `M` and `NM` are the numbers of modes and meshes, or 0 for
    /// "as the model says" ([`dim`]).
    #[inline(always)]
    fn step<S: ContactSystem + ?Sized, K: Kernels, const M: usize, const NM: usize>(
        &mut self,
        sys: &mut S,
        t1: f64,
        tau: f64,
        regular: bool,
        exact_speed: bool,
        mid: bool,
    ) -> Result<()> {
        let (m, nm, constant) = {
            let md = sys.modal();
            (dim::<M>(md.modes), dim::<NM>(md.meshes), md.constant_speed)
        };
        let m2 = 2 * m;
        if !regular {
            let c = &self.states[self.cur];
            self.scratch.fill::<K>(tau, c, nm, false);
        }
        // Disjoint borrows of the work buffers, as slices of their exact lengths (no bounds
        // checks or reloads of the vector headers in the loops below).
        let Self {
            states,
            cur,
            z,
            zs,
            g0: g0v,
            gm: gmv,
            gk: gkv,
            bu,
            g1s,
            u0,
            u1,
            um,
            k,
            e,
            s,
            dk,
            delta,
            amat,
            r,
            r_prev,
            sq,
            gs0,
            gsp,
            gse,
            t_speed,
            dt_speed,
            with_impulse,
            with_integrals,
            g2s,
            u1s: u1s_acc,
            u2s: u2s_acc,
            zh,
            g1h,
            g2h,
            u1h,
            u2h,
            scratch,
            hist,
            ..
        } = self;
        let c = &states[*cur];
        let co = match (regular, *hist) {
            (true, true) => &c.quad,
            (true, false) => &c.reg,
            _ => &*scratch,
        };
        let torque = sys.torque(t1);
        // g(t1) without its mesh part: ĝ T (+ the speed part, extrapolated linearly from the
        // two previous steps; replaced by its actual value after the step).
        {
            let gk = &mut gkv[..m2];
            lanes(m2, [&c.bt[..m2]], [gk], |[b], _| [b * torque]);
            if !constant {
                let a = (t1 - *t_speed) / *dt_speed;
                let (gse, gs0, gsp) = (&mut gse[..m2], &gs0[..m2], &gsp[..m2]);
                lanes(m2, [gs0, gsp], [gse, &mut *gk], |[g0, gp], [_, g]| {
                    let x = g0 + a * (g0 - gp);
                    [x, g + x]
                });
            }
        }
        // Predictor z* = e z + a₀ g₀ + a₁ g₁' (+ a₋ g₋): z₁ = z* + a₁ ⊙ (mesh part of g₁).
        let (z, zs) = (&mut z[..m2], &mut zs[..m2]);
        let (g0, gm, gk) = (&mut g0v[..m2], &mut gmv[..m2], &mut gkv[..m2]);
        let (ce, ca0, ca1, cam) = (&co.e[..m2], &co.a0[..m2], &co.a1[..m2], &co.am[..m2]);
        if co.quadratic {
            cmul_sum(zs, m, [(ce, &*z), (ca0, &*g0), (ca1, &*gk), (cam, &*gm)]);
        } else {
            cmul_sum(zs, m, [(ce, &*z), (ca0, &*g0), (ca1, &*gk)]);
        }
        let hv = K::dot_inline(&c.chr[..m2], zs);
        let (k, e) = (&mut k[..nm], &mut e[..nm]);
        sys.mesh_state(t1, hv, k, e);
        let (dk, s) = (&mut dk[..nm], &mut s[..nm]);
        lanes(nm, [k, e, &c.k_frozen[..nm]], [dk, s], |[k, e, kf], _| {
            [k - kf, k * e]
        });
        // (I + G diag(dk)) δ = δ* + G s.
        let (delta, amat) = (&mut delta[..nm], &mut amat[..nm * nm]);
        // δ*_a + Σ_b G_ab s_b is summed over b in order for every a at once (columns of G,
        // `gt`), and the matrix is formed row by row: element for element the operations of
        // a row-by-row loop, so the same bits, but as vector loops over a and over b.
        let (gmat, gt) = (&co.g[..nm * nm], &co.gt[..nm * nm]);
        let czr = &c.czr[..nm * m2];
        dot_rows_inline::<K>(czr, zs, delta);
        axpy_cols_inline::<K>(delta, s, gt);
        // Almost always by its Neumann series (`solve_neumann`); elimination where that
        // would converge slowly or the size has no fixed-size path.
        let solved = solve_neumann(gt, dk, delta, nm) || {
            for a in 0..nm {
                let arow = &mut amat[a * nm..(a + 1) * nm];
                K::mul(arow, &gmat[a * nm..(a + 1) * nm], dk);
                arow[a] += 1.0;
            }
            solve_dense(amat, delta, nm)
        };
        if !solved {
            return Err(Error::Numerical(format!(
                "exponential integrator: singular mesh system at t = {t1:.9e} s"
            )));
        }
        let u1s = &mut u1[..nm];
        lanes(nm, [s, dk, delta], [u1s], |[s, dk, d], _| [s - dk * d]);
        if !u1s.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical(format!(
                "exponential integrator: non-finite (NaN/inf) mesh force at t = {t1:.9e} s"
            )));
        }
        // Mesh part of g₁: B_m u₁; then g₁ = g₁' + B_m u₁ (into gk).
        let bu = &mut bu[..m2];
        bu.fill(0.0);
        axpy_cols_inline::<K>(bu, u1s, &c.bmc[..nm * m2]);
        lanes(m2, [&*bu], [&mut *gk], |[b], [g]| [g + b]);
        // G₁ = ∫g and G₂ = ∬g since the state's entry (in `g1s`, `g2s`): ∫z and ∬z follow from
        // them and z where they are read (`integrals_at`), S₁ = (z − z_s − G₁)/λ.
        let (g1s, g2s) = (&mut g1s[..m2], &mut g2s[..m2]);
        if mid {
            // The midpoint from the same input polynomial, before z and the sums move on.
            debug_assert!(regular);
            let mc = if co.quadratic {
                &c.mid_quad
            } else {
                &c.mid_reg
            };
            let v = [&*z, &*g0, &*gk, &*gm];
            weigh4(&mut zh[..m2], m, [&mc.e, &mc.b0, &mc.b1, &mc.bm], v);
            if *with_impulse {
                let ([w0, w1, wm], [v0, v1, vm], h) = (mc.w, mc.v, mc.h);
                let (gq0, gq1, gqm) = (&g0[..m2], &gk[..m2], &gm[..m2]);
                if *with_integrals {
                    input_sums_mid::<K>(
                        &mut g1h[..m2],
                        &mut g2h[..m2],
                        g1s,
                        g2s,
                        gq0,
                        gq1,
                        gqm,
                        [w0, w1, wm],
                        [v0, v1, vm],
                        h,
                    );
                } else {
                    lanes(
                        m2,
                        [&*g1s, gq0, gq1, gqm],
                        [&mut g1h[..m2]],
                        |[a, x0, x1, xm], _| [a + (w0 * x0 + w1 * x1 + wm * xm)],
                    );
                }
                lanes(
                    nm,
                    [&u1s_acc[..nm], &u2s_acc[..nm], u0, u1s, um],
                    [&mut u1h[..nm], &mut u2h[..nm]],
                    |[a, a2, x0, x1, xm], _| {
                        [
                            a + (w0 * x0 + w1 * x1 + wm * xm),
                            a2 + h * a + (v0 * x0 + v1 * x1 + vm * xm),
                        ]
                    },
                );
            }
        }
        // z₁ = z* + a₁ ⊙ B_m u₁.
        {
            let (zr, zi) = z.split_at_mut(m);
            let (sr, si) = zs.split_at(m);
            let (ar, ai) = ca1.split_at(m);
            let (br, bi) = bu.split_at(m);
            for i in 0..m {
                zr[i] = sr[i] + (ar[i] * br[i] - ai[i] * bi[i]);
                zi[i] = si[i] + (ar[i] * bi[i] + ai[i] * br[i]);
            }
        }
        if *with_impulse {
            // Accumulate; projected onto J, Q and K only where read (`integrals_at`).
            let (u0, um) = (&u0[..nm], &um[..nm]);
            let (u1acc, u2acc) = (&mut u1s_acc[..nm], &mut u2s_acc[..nm]);
            let (w0, w1, wm) = (co.w0, co.w1, co.wm);
            let (gq0, gq1, gqm) = (&g0[..m2], &gk[..m2], &gm[..m2]);
            if *with_integrals {
                let (v0, v1, vm) = (co.v0, co.v1, co.vm);
                input_sums::<K>(g1s, g2s, gq0, gq1, gqm, [w0, w1, wm], [v0, v1, vm], tau);
                lanes(
                    nm,
                    [u0, u1s, um],
                    [u1acc, u2acc],
                    |[x0, x1, xm], [a, a2]| {
                        [
                            a + (w0 * x0 + w1 * x1 + wm * xm),
                            a2 + (tau * a + (v0 * x0 + v1 * x1 + vm * xm)),
                        ]
                    },
                );
            } else {
                lanes(m2, [gq0, gq1, gqm], [&mut *g1s], |[x0, x1, xm], [a]| {
                    [a + (w0 * x0 + w1 * x1 + wm * xm)]
                });
                lanes(nm, [u0, u1s, um], [u1acc], |[x0, x1, xm], [a]| {
                    [a + (w0 * x0 + w1 * x1 + wm * xm)]
                });
            }
        }
        *hist = regular;
        // g₋ ← g₀, g₀ ← g₁ (gk's old contents are overwritten by the next step).
        std::mem::swap(gmv, g0v);
        std::mem::swap(g0v, gkv);
        // u₋ ← u₀, u₀ ← u₁.
        std::mem::swap(um, u0);
        std::mem::swap(u0, u1);
        if !constant && exact_speed {
            // The actual speed terms at t1 from the new z, and their input part, which
            // replaces the extrapolated one in g(t1). (Between evaluations g(t1) keeps the
            // extrapolated part, so the input stays continuous from step to step.)
            let md = sys.modal();
            let om = sys.omega_c(t1);
            let dw = om - md.omega_ref;
            let dw2 = om * om - md.omega_ref * md.omega_ref;
            std::mem::swap(r_prev, r);
            let nt = r.len();
            let (sq, z) = (&mut sq[..2 * nt], &z[..m2]);
            dot_rows_inline::<K>(&c.sp[..2 * nt * m2], z, sq);
            let (qt, qdt) = sq.split_at(nt);
            speed_forces(dw, dw2, qt, qdt, r);
            // gs₋ ← gs₀, gs₀ ← L₊,η̇ Φᵀ f(t1); g(t1) += gs₀ − gs_extrapolated.
            std::mem::swap(gsp, gs0);
            let (gs0, gse, g0) = (&mut gs0[..m2], &gse[..m2], &mut g0v[..m2]);
            let (g0r, g0i) = gs0.split_at_mut(m);
            dot_rows_inline::<K>(&c.ltre[..m * nt], r, g0r);
            dot_rows_inline::<K>(&c.ltim[..m * nt], r, g0i);
            lanes(m2, [&*gs0, gse], [g0], |[s, x], [g]| [g + (s - x)]);
            *dt_speed = t1 - *t_speed;
            *t_speed = t1;
        }
        Ok(())
    }

    /// Report the grid point i at t: [q, q̇(, J)] to `out`.
    #[inline(always)]
    fn emit<K: Kernels, const M: usize>(
        &mut self,
        out: &mut dyn FnMut(usize, f64, &[f64]),
        i: usize,
        t: f64,
        (n, nm): (usize, usize),
    ) {
        self.output::<K, M>(n);
        let len = match (self.with_impulse, self.with_integrals) {
            (false, _) => 2 * n,
            (true, false) => 2 * n + nm,
            (true, true) => 3 * n + 2 * nm,
        };
        out(i, t, &self.yout[..len]);
    }

    /// Start carrying J, Q and K at t (the first grid point, see [`Integrator::integrate_grid`]):
    /// Q = K = 0, J = F_ref t, and empty sums.
    fn start_integrals(&mut self, t: f64) {
        self.with_impulse = true;
        self.with_integrals = true;
        for (j, f) in self.impulse.iter_mut().zip(&self.fref) {
            *j = f * t;
        }
        self.qint.fill(0.0);
        self.kint.fill(0.0);
        self.g1s.fill(0.0);
        self.g2s.fill(0.0);
        self.zst.copy_from_slice(&self.z);
        self.u1s.fill(0.0);
        self.u2s.fill(0.0);
        self.t_s = t;
    }

    /// Report the grid point i at t, the middle of the step just taken, from the state and
    /// sums that the step left in `zh` … `u2h` ([`MidCoef`]).
    #[inline(always)]
    fn emit_mid<K: Kernels, const M: usize>(
        &mut self,
        out: &mut dyn FnMut(usize, f64, &[f64]),
        i: usize,
        t: f64,
        dims: (usize, usize),
    ) {
        let swap = |s: &mut Self| {
            std::mem::swap(&mut s.z, &mut s.zh);
            std::mem::swap(&mut s.g1s, &mut s.g1h);
            std::mem::swap(&mut s.g2s, &mut s.g2h);
            std::mem::swap(&mut s.u1s, &mut s.u1h);
            std::mem::swap(&mut s.u2s, &mut s.u2h);
        };
        swap(self);
        let t_now = std::mem::replace(&mut self.t_now, t);
        self.emit::<K, M>(out, i, t, dims);
        self.t_now = t_now;
        swap(self);
    }

    /// Write the output state [q, q̇, J] at the current z: the selected displacements and
    /// (when asked for) velocities; the others stay at zero.
    #[inline(always)]
    fn output<K: Kernels, const M: usize>(&mut self, n: usize) {
        let c = &self.states[self.cur];
        let m2 = 2 * dim::<M>(self.z.len() / 2);
        let z = &self.z[..m2];
        let yout = &mut self.yout;
        if self.out_dofs.is_empty() {
            dot_rows::<K>(&c.oqr[..n * m2], z, &mut yout[..n]);
        } else {
            dot_rows_at_inline::<K>(&c.oqr, &self.out_dofs, z, |d, v| yout[d] = v);
        }
        if !self.no_velocity {
            dot_rows::<K>(&c.ovr[..n * m2], z, &mut yout[n..2 * n]);
        }
        if self.with_impulse {
            self.integrals_at::<K>(self.t_now, Fold::Output { n });
        }
    }

    /// J, Q and K at t (the time of the current z) from their values at the state's entry
    /// t_s and the sums since (fields `s1` … `u2s`), D = t − t_s, J̃_s = J_s − F_ref t_s:
    ///
    /// ```text
    /// J_j = J_s,j + k̂_j Re(C_z,j S₁) − U₁,j
    /// K_j = K_s,j + J̃_s,j D − F_ref,j D²/2 + k̂_j Re(C_z,j S₂) − U₂,j
    /// Q_d = Q_s,d + Re(oq_d S₁) − q_d(t₀) D
    /// ```
    ///
    /// (the per-step sums of the module doc, regrouped). `Fold::State` makes them the new
    /// starting values (a contact change: the next state's rows differ) and clears the sums;
    /// `Fold::Output` writes them to the reported state, where J is left at zero when the
    /// integrals are carried (no caller of that form reads it).
    #[inline(always)]
    fn integrals_at<K: Kernels>(&mut self, t: f64, fold: Fold) {
        let c = &self.states[self.cur];
        let m2 = self.z.len();
        let d = t - self.t_s;
        {
            // S₁ = (z − z_s − G₁)/λ, S₂ = (S₁ − D z_s − G₂)/λ (ż = λz + g integrated).
            let m = m2 / 2;
            fn half(v: &[f64], m: usize) -> (&[f64], &[f64]) {
                v[..2 * m].split_at(m)
            }
            let (zr, zi) = half(&self.z, m);
            let (cr, ci) = half(&self.zst, m);
            let (gr, gi) = half(&self.g1s, m);
            let (mr, mi) = half(&c.ilam, m);
            let (s1r, s1i) = self.s1[..m2].split_at_mut(m);
            integrals_from_state::<K>(s1r, s1i, zr, zi, cr, ci, gr, gi, mr, mi, 1.0);
            if self.with_integrals {
                let (s1r, s1i) = half(&self.s1, m);
                let (gr, gi) = half(&self.g2s, m);
                let (s2r, s2i) = self.s2[..m2].split_at_mut(m);
                integrals_from_state::<K>(s2r, s2i, s1r, s1i, cr, ci, gr, gi, mr, mi, d);
            }
        }
        let (s1, s2) = (&self.s1[..m2], &self.s2[..m2]);
        let (ks, fref, t_s) = (&c.k_frozen, &self.fref, self.t_s);
        match fold {
            Fold::State => {
                // K from the J at t_s, then J (so every K reads its J before it moves on).
                if self.with_integrals {
                    let (kint, impulse, u2s) = (&mut self.kint, &self.impulse, &self.u2s);
                    dot_rows_at::<K>(&c.czr, &self.k_list, s2, |j, cz| {
                        kint[j] += (impulse[j] - fref[j] * t_s) * d - 0.5 * fref[j] * d * d
                            + ks[j] * cz
                            - u2s[j];
                    });
                }
                let (impulse, u1s) = (&mut self.impulse, &self.u1s);
                dot_rows_at::<K>(&c.czr, &self.k_list, s1, |j, cz| {
                    impulse[j] = impulse[j] + ks[j] * cz - u1s[j];
                });
                if self.with_integrals {
                    let (qint, q0) = (&mut self.qint, &self.q0);
                    dot_rows_at::<K>(&c.oqr, &self.int_list, s1, |q, oq| {
                        qint[q] += oq - q0[q] * d;
                    });
                }
                self.g1s.fill(0.0);
                self.g2s.fill(0.0);
                self.u1s.fill(0.0);
                self.u2s.fill(0.0);
                self.t_s = t;
            }
            Fold::Output { n } => {
                let nm = self.impulse.len();
                let (yj, rest) = self.yout[2 * n..].split_at_mut(nm);
                let impulse = &self.impulse;
                if self.with_integrals {
                    // J stays at zero here: `size` zeroes it, and only the branch below (a
                    // run without the integrals) writes it (a fill per point was a memset
                    // call, 0.3 % of the dataset path's instructions).
                    debug_assert!(yj.iter().all(|&v| v == 0.0));
                    let (yq, yk) = rest.split_at_mut(n);
                    let (kint, u2s) = (&self.kint, &self.u2s);
                    dot_rows_at_inline::<K>(&c.czr, &self.k_list, s2, |j, cz| {
                        yk[j] = kint[j] + (impulse[j] - fref[j] * t_s) * d - 0.5 * fref[j] * d * d
                            + ks[j] * cz
                            - u2s[j];
                    });
                    let (qint, q0) = (&self.qint, &self.q0);
                    dot_rows_at_inline::<K>(&c.oqr, &self.int_list, s1, |q, oq| {
                        yq[q] = qint[q] + oq - q0[q] * d;
                    });
                } else {
                    let u1s = &self.u1s;
                    dot_rows_at_inline::<K>(&c.czr, &self.k_list, s1, |j, cz| {
                        yj[j] = impulse[j] + ks[j] * cz - u1s[j];
                    });
                }
            }
        }
    }
}

/// What [`ExpIntegrator::integrals_at`] does with J, Q and K.
#[derive(Debug, Clone, Copy)]
enum Fold {
    /// Make them the starting values of the next contact state.
    State,
    /// Write them to the reported state (of n DOFs).
    Output { n: usize },
}

impl<S: ContactSystem + ?Sized> Integrator<S> for ExpIntegrator {
    /// Integrate from (t0, y0) to t_end, y0 = [q, q̇], [q, q̇, J] (J, the mesh impulses, are
    /// then integrated and reported too; q must be M-orthogonal to the rigid-body mode) or
    /// [q, q̇, J, Q, K] (the band-limited path), reporting the same at every grid point. Steps
    /// lie on a lattice of p equal steps of at most [`MAX_STEP_S`] per two grid spacings (a
    /// grid point in the middle of a step comes from its dense output, module doc) and end on
    /// every breakpoint of the system. With Q and K carried, J, Q and K are integrated from
    /// the first grid point on, from J = F_ref t, Q = K = 0 there (their values in y0 are not
    /// used when that point lies after t0): the outputs are derivatives of Q and K, which a
    /// constant does not change.
    fn integrate_grid(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        let md = sys.modal();
        let choice = KERNEL_CHOICE.load(std::sync::atomic::Ordering::Relaxed);
        let sizes = if choice == 2 {
            (0, 0)
        } else {
            (md.modes, md.meshes)
        };
        // The model sizes of 3, 4, 5 and 6 planets (3(N + 3) DOFs less the rigid-body mode,
        // 2N meshes) get their own compiled loop; any other size the general one.
        match sizes {
            (17, 6) => self.grid_cpu::<S, 17, 6>(sys, t0, y0, t_end, grid, out),
            (20, 8) => self.grid_cpu::<S, 20, 8>(sys, t0, y0, t_end, grid, out),
            (23, 10) => self.grid_cpu::<S, 23, 10>(sys, t0, y0, t_end, grid, out),
            (26, 12) => self.grid_cpu::<S, 26, 12>(sys, t0, y0, t_end, grid, out),
            _ => self.grid_cpu::<S, 0, 0>(sys, t0, y0, t_end, grid, out),
        }
    }

    fn select_outputs(&mut self, dofs: &[bool], velocity: bool) {
        self.out_dofs = if dofs.iter().all(|&k| k) {
            Vec::new()
        } else {
            (0..dofs.len()).filter(|&d| dofs[d]).collect()
        };
        self.no_velocity = !velocity;
    }

    fn select_integrals(&mut self, dofs: &[bool], meshes: &[bool], force_ref: &[f64]) {
        self.fref = force_ref.to_vec();
        let list = |sel: &[bool]| -> Option<Vec<usize>> {
            if sel.iter().all(|&k| k) {
                None
            } else {
                Some((0..sel.len()).filter(|&d| sel[d]).collect())
            }
        };
        self.int_select = list(dofs);
        self.k_select = list(meshes);
    }
}

impl ExpIntegrator {
    /// [`ExpIntegrator::grid_body`], compiled for AVX2 when the CPU has it.
    fn grid_cpu<S: ContactSystem + ?Sized, const M: usize, const NM: usize>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2")
            && KERNEL_CHOICE.load(std::sync::atomic::Ordering::Relaxed) == 0
        {
            // SAFETY: the CPU reports AVX2.
            return unsafe { self.grid_avx2::<S, M, NM>(sys, t0, y0, t_end, grid, out) };
        }
        self.grid_body::<S, Portable, M, NM>(sys, t0, y0, t_end, grid, out)
    }

    /// [`ExpIntegrator::grid_body`] compiled for AVX2 (without FMA, so that results are
    /// bit-identical to the generic build).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn grid_avx2<S: ContactSystem + ?Sized, const M: usize, const NM: usize>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        self.grid_body::<S, Avx2, M, NM>(sys, t0, y0, t_end, grid, out)
    }

    /// The integration loop of [`Integrator::integrate_grid`].
    #[inline(always)]
    fn grid_body<S: ContactSystem + ?Sized, K: Kernels, const M: usize, const NM: usize>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        let md = sys.modal().clone();
        let (n, m, nm) = (md.ndof, md.modes, md.meshes);
        let (with_impulse, with_integrals) = match y0.len() {
            l if l == 2 * n => (false, false),
            l if l == 2 * n + nm => (true, false),
            l if l == 3 * n + 2 * nm => (true, true),
            l => {
                return Err(Error::input(
                    "y0",
                    format!(
                        "must have {}, {} or {} entries, got {l}",
                        2 * n,
                        2 * n + nm,
                        3 * n + 2 * nm
                    ),
                ))
            }
        };
        if t_end < t0 || !t0.is_finite() || !t_end.is_finite() {
            return Err(Error::input(
                "t_end",
                format!("must be finite and ≥ t0 = {t0}, got {t_end}"),
            ));
        }
        if grid.n > 0 && (grid.t_first < t0 - 1e-12 || grid.t_last() > t_end + 1e-9) {
            return Err(Error::input(
                "grid",
                format!("must lie in [{t0}, {t_end}] s"),
            ));
        }
        if let Some(&d) = self.out_dofs.iter().find(|&&d| d >= n) {
            return Err(Error::input(
                "select_outputs",
                format!("DOF {d} selected, the system has {n}"),
            ));
        }
        self.size(&md);
        self.fingerprint = fingerprint(&md);
        self.with_impulse = with_impulse;
        // η = Φᵀ M q, η̇ = Φᵀ M q̇.
        for i in 0..m {
            let (mut a, mut b) = (0.0, 0.0);
            for d in 0..n {
                let p = md.phi[d * m + i] * md.mass[d];
                a += p * y0[d];
                b += p * y0[n + d];
            }
            self.y[i] = a;
            self.y[m + i] = b;
        }
        if with_impulse {
            self.impulse.copy_from_slice(&y0[2 * n..2 * n + nm]);
        }
        self.with_integrals = with_integrals;
        if with_integrals {
            self.qint.copy_from_slice(&y0[2 * n + nm..3 * n + nm]);
            self.kint.copy_from_slice(&y0[3 * n + nm..]);
            if self.fref.len() != nm {
                return Err(Error::input(
                    "select_integrals",
                    format!(
                        "{} reference forces, the system has {nm} meshes",
                        self.fref.len()
                    ),
                ));
            }
            self.q0.copy_from_slice(&y0[..n]);
            self.int_list = match &self.int_select {
                Some(l) => l.clone(),
                None => (0..n).collect(),
            };
            if let Some(&d) = self.int_list.iter().find(|&&d| d >= n) {
                return Err(Error::input(
                    "select_integrals",
                    format!("DOF {d} selected, the system has {n}"),
                ));
            }
            // Unselected integrals are reported as zero.
            for d in 0..n {
                if !self.int_list.contains(&d) {
                    self.qint[d] = 0.0;
                }
            }
        }
        // J and K of the wanted meshes (all unless the integrals are carried: J alone is
        // reported for every mesh).
        self.k_list = match (&self.k_select, with_integrals) {
            (Some(l), true) => l.clone(),
            _ => (0..nm).collect(),
        };
        if let Some(&j) = self.k_list.iter().find(|&&j| j >= nm) {
            return Err(Error::input(
                "select_integrals",
                format!("mesh {j} selected, the system has {nm}"),
            ));
        }
        if with_integrals {
            // Unselected impulse integrals are reported as zero.
            for j in 0..nm {
                if !self.k_list.contains(&j) {
                    self.kint[j] = 0.0;
                }
            }
        }
        // The step lattice t_first + k·hs: p steps of at most MAX_STEP_S per two grid spacings.
        // For odd p every second grid point lies in the middle of a step (1.5 steps per spacing
        // on the 80 kHz grid of a 20 kHz output) and is reported from the step's dense output.
        let dt = if grid.n > 1 { grid.dt } else { MAX_STEP_S };
        let p = ((2.0 * dt / MAX_STEP_S) * (1.0 - 1e-9)).ceil().max(1.0) as i64;
        let hs = 2.0 * dt / p as f64;
        let tol = 1e-7 * hs;
        let mut t = t0;
        if !md.constant_speed {
            self.speed_terms::<K>(&md, sys.omega_c(t));
            self.r_prev.copy_from_slice(&self.r);
        }
        self.t_speed = t;
        self.dt_speed = hs;
        self.t_s = t;
        self.t_now = t;
        // With the integrals carried (the band-limited path) every output is a derivative of
        // Q or K, which a constant in Q, J or K does not change: they start at the first grid
        // point, from Q = K = 0 and J = F_ref t (J − F_ref t = 0), and the settling interval
        // runs without them (no ∫z, ∬z or sums per step).
        let mut pending = with_integrals && grid.n > 0 && grid.t_first > t0 + tol;
        if pending {
            self.with_impulse = false;
            self.with_integrals = false;
        }
        let mut tb = sys.next_break(t);
        self.enter::<S, K>(sys, t, tb, hs)?;
        let mut stats = IntegrationStats::default();
        let mut next_out = 0usize;
        if grid.n > 0 && (grid.t_first - t).abs() <= tol {
            self.emit::<K, M>(out, 0, grid.time(0), (n, nm));
            next_out = 1;
        }
        // With odd p the last grid point may lie in the middle of a step: that step is
        // finished on the lattice instead of ending short at t_end, so that the point is
        // reported like every other one in that position (a periodic run compares them).
        let t_end = if p % 2 == 1 && grid.n > 0 {
            let k = ((t_end - grid.t_first) / hs - 1e-7).ceil();
            (grid.t_first + k * hs).max(t_end)
        } else {
            t_end
        };
        let max_steps = (((t_end - t0) / hs) * 4.0) as u64 + 1_000_000;
        while t < t_end - tol {
            // Next point of the step lattice t_first + k·hs after t.
            let kn = ((t - grid.t_first) / hs + 1e-7).floor() as i64 + 1;
            let mut t1 = (grid.t_first + kn as f64 * hs).min(t_end);
            let mut on_lattice = true;
            let mut landing = false;
            if let Some(b) = tb {
                if b <= t + tol {
                    // A breakpoint at the current time: enter the next state without stepping.
                    tb = sys.next_break(b.max(t));
                    self.enter::<S, K>(sys, t, tb, hs)?;
                    continue;
                }
                if b < t1 - tol {
                    t1 = b;
                    on_lattice = false;
                    landing = true;
                } else if b <= t1 + tol {
                    landing = true;
                }
            }
            let mut tau = t1 - t;
            let mut regular = (tau - hs).abs() <= 1e-9 * hs;
            // The next position t_first + i·dt of the grid (for any integer i, so that the
            // steps do not depend on where the grid starts or ends) inside the step: in the
            // middle of a regular step a grid point there is reported from the step's dense
            // output; anywhere else the step ends there.
            let mut mid = false;
            if p % 2 == 1 {
                let ig = ((t - grid.t_first) / dt + 1e-7).floor() + 1.0;
                let tg = grid.t_first + ig * dt;
                if tg > t + tol && tg < t1 - tol {
                    if regular && (tg - (t + 0.5 * tau)).abs() <= tol {
                        mid = ig >= 0.0 && (ig as usize) == next_out && next_out < grid.n;
                    } else {
                        t1 = tg;
                        on_lattice = false;
                        landing = false;
                        tau = t1 - t;
                        regular = false;
                    }
                }
            }
            // The speed terms are evaluated every SPEED_STRIDE lattice points and at every
            // contact change (where `enter` projects them into the new state's basis).
            let exact_speed = landing || (on_lattice && kn.rem_euclid(SPEED_STRIDE) == 0);
            self.step::<S, K, M, NM>(sys, t1, tau, regular, exact_speed, mid)?;
            self.t_now = t1;
            stats.steps += 1;
            stats.rhs_evals += 1;
            if stats.steps > max_steps {
                return Err(Error::Numerical(format!(
                    "exponential integrator: more than {max_steps} steps by t = {t1:.6e} s"
                )));
            }
            t = t1;
            if mid {
                let i = next_out;
                self.emit_mid::<K, M>(out, i, grid.time(i), (n, nm));
                next_out += 1;
            }
            if next_out < grid.n && (grid.time(next_out) - t).abs() <= tol {
                if pending {
                    pending = false;
                    self.start_integrals(t);
                }
                self.emit::<K, M>(out, next_out, grid.time(next_out), (n, nm));
                next_out += 1;
            }
            if landing {
                tb = sys.next_break(t);
                self.enter::<S, K>(sys, t, tb, hs)?;
            }
        }
        while next_out < grid.n {
            self.emit::<K, M>(out, next_out, grid.time(next_out), (n, nm));
            next_out += 1;
        }
        stats.contact_states = self.states.len() as u64;
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phi_functions_match_their_definitions() {
        for &(re, im) in &[
            (0.3, 0.1),
            (-0.02, 1.6),
            (-1.2, 0.4),
            (1e-6, 1e-5),
            (-0.45, 0.2),
            (0.7, -0.7),
            (0.72, 0.7),
            (-0.055, 1.099),
            (0.0, 1.25),
            (-0.01, 0.999),
        ] {
            let x = C64::new(re, im);
            let [p0, p1, p2, p3, p4] = phis(x);
            let one = C64::new(1.0, 0.0);
            // φ_{k+1} = (φ_k − 1/k!)/x, evaluated where it does not cancel (|x| ≥ 0.1).
            if x.norm() > 0.1 {
                assert!((p0 - x.exp()).norm() < 1e-14);
                assert!((p1 - (p0 - one) / x).norm() < 1e-13);
                assert!((p2 - (p1 - one) / x).norm() < 1e-12);
                assert!((p3 - (p2 - one * 0.5) / x).norm() < 1e-11);
                assert!((p4 - (p3 - one / 6.0) / x).norm() < 1e-10);
            } else {
                assert!((p1 - one).norm() < 1e-4 && (p2 - one * 0.5).norm() < 1e-4);
                assert!((p3 - one / 6.0).norm() < 1e-4);
                assert!((p4 - one / 24.0).norm() < 1e-4);
            }
        }
    }

    /// The four-lane series (`Phis4`, used by `StepCoef::fill`) gives the bits of `phis` lane
    /// by lane, on arguments across the series disc |x| < 1.2.
    #[test]
    fn four_lane_phi_series_has_the_bits_of_phis() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..500 {
            let mut x = Phis4::default();
            let mut args = [C64::new(0.0, 0.0); 4];
            for l in 0..4 {
                // Damped modes: Re ≤ 0, |x| up to 1.2.
                let v = C64::new(-0.12 * next().abs(), 1.19 * next());
                args[l] = v;
                (x.xr[l], x.xi[l]) = (v.re, v.im);
            }
            x.series();
            for l in 0..4 {
                let p = phis(args[l]);
                for (k, want) in p.into_iter().enumerate() {
                    assert_eq!(
                        x.p[0][k][l].to_bits(),
                        want.re.to_bits(),
                        "Re phi{k}({})",
                        args[l]
                    );
                    assert_eq!(
                        x.p[1][k][l].to_bits(),
                        want.im.to_bits(),
                        "Im phi{k}({})",
                        args[l]
                    );
                }
            }
        }
    }

    /// The four-row kernel gives every row the bits of the one-row kernel, for every length
    /// (each tail of 0–3), in both kernel sets, and so do the row helpers built on it; the
    /// four-column update gives the bits of one update per column.
    #[test]
    fn four_row_and_four_column_kernels_have_the_bits_of_one() {
        // Values of mixed sign and size, so that the order of the additions shows.
        let val = |i: usize| {
            let x = ((i * 7919) % 1009) as f64 / 1009.0 - 0.5;
            x * 10f64.powi((i % 13) as i32 - 6)
        };
        for len in 0..=47 {
            let rows: Vec<f64> = (0..9 * len).map(val).collect();
            let v: Vec<f64> = (0..len).map(|i| val(i + 5000)).collect();
            let row = |r: usize| &rows[r * len..(r + 1) * len];
            let check = |got: [f64; 4], want: [f64; 4], kind: &str| {
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!(g.to_bits(), w.to_bits(), "{kind}, length {len}");
                }
            };
            let one = [0, 1, 2, 3].map(|r| dot(row(r), &v));
            check(
                Portable::dot4([row(0), row(1), row(2), row(3)], &v),
                one,
                "portable",
            );
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let one = [0, 1, 2, 3].map(|r| Avx2::dot(row(r), &v));
                check(
                    Avx2::dot4([row(0), row(1), row(2), row(3)], &v),
                    one,
                    "avx2",
                );
                for (a, b) in one.iter().zip([0, 1, 2, 3].map(|r| dot(row(r), &v))) {
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "avx2 against portable, length {len}"
                    );
                }
            }
            // All 9 rows (two groups of four and one more), and a list of 7 of them.
            let mut out = vec![0.0; 9];
            dot_rows::<Portable>(&rows, &v, &mut out);
            for (r, o) in out.iter().enumerate() {
                assert_eq!(
                    o.to_bits(),
                    dot(row(r), &v).to_bits(),
                    "row {r}, length {len}"
                );
            }
            let idx = [8usize, 0, 3, 5, 1, 7, 2];
            let mut seen = Vec::new();
            dot_rows_at::<Portable>(&rows, &idx, &v, |i, d| seen.push((i, d)));
            assert_eq!(seen.iter().map(|p| p.0).collect::<Vec<_>>(), idx);
            for (i, d) in seen {
                assert_eq!(
                    d.to_bits(),
                    dot(row(i), &v).to_bits(),
                    "row {i}, length {len}"
                );
            }
            // Nine columns added to v: one axpy per column in order, against the four-column
            // kernels.
            let alpha: Vec<f64> = (0..9).map(|c| val(c + 9000)).collect();
            let mut want = v.clone();
            for (c, &a) in alpha.iter().enumerate() {
                Portable::axpy(&mut want, a, row(c));
            }
            let mut got = v.clone();
            axpy_cols::<Portable>(&mut got, &alpha, &rows);
            let same =
                |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same(&got, &want), "portable columns, length {len}");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut got = v.clone();
                axpy_cols::<Avx2>(&mut got, &alpha, &rows);
                assert!(same(&got, &want), "avx2 columns, length {len}");
            }
        }
    }

    #[test]
    fn lanes_has_the_bits_of_the_plain_loop() {
        // Every length around the chunk size, two outputs updated in place from three inputs
        // (the form of the step's mesh sums), against the same expression in a plain loop.
        let val = |i: usize, k: usize| ((i * 7 + k * 13) as f64 * 0.37).sin() * 1e3 + 0.1;
        for n in 0..=13 {
            let ins: Vec<Vec<f64>> = (0..3)
                .map(|k| (0..n + 2).map(|i| val(i, k)).collect())
                .collect();
            let start: Vec<Vec<f64>> = (3..5)
                .map(|k| (0..n + 1).map(|i| val(i, k)).collect())
                .collect();
            let (w, tau) = ([0.3, -1.7, 2.9e-3], 8.3e-6);
            let f = |[x0, x1, xm]: [f64; 3], [a, a2]: [f64; 2]| {
                [
                    a + (w[0] * x0 + w[1] * x1 + w[2] * xm),
                    a2 + (tau * a + (w[2] * x0 - w[0] * x1 + w[1] * xm)),
                ]
            };
            let (mut o1, mut o2) = (start[0].clone(), start[1].clone());
            lanes(n, [&ins[0], &ins[1], &ins[2]], [&mut o1, &mut o2], f);
            for i in 0..n + 1 {
                let want = if i < n {
                    f(
                        [ins[0][i], ins[1][i], ins[2][i]],
                        [start[0][i], start[1][i]],
                    )
                } else {
                    // Past n nothing is touched.
                    [start[0][i], start[1][i]]
                };
                assert_eq!(
                    [o1[i].to_bits(), o2[i].to_bits()],
                    want.map(f64::to_bits),
                    "n {n} i {i}"
                );
            }
        }
    }

    #[test]
    fn neumann_solve_matches_elimination() {
        // G from a fixed pattern, Δk scaled to a range of norms ‖G diag(Δk)‖∞.
        for n in [6usize, 8, 10, 12] {
            let g: Vec<f64> = (0..n * n)
                .map(|i| {
                    let (r, c) = (i / n, i % n);
                    let v = (((r * 7 + c * 3) % 11) as f64 - 5.0) / 5.0;
                    if r == c {
                        2.0 + v.abs()
                    } else {
                        v
                    }
                })
                .collect();
            let gt: Vec<f64> = (0..n * n).map(|i| g[(i % n) * n + i / n]).collect();
            let norm1: f64 = (0..n)
                .map(|r| (0..n).map(|c| g[r * n + c].abs()).sum::<f64>())
                .fold(0.0, f64::max);
            let x0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.1).collect();
            for target in [1e-6, 1e-4, 3e-3, 1e-2, 0.049] {
                let dk: Vec<f64> = (0..n)
                    .map(|j| target / norm1 * if j % 3 == 1 { -1.0 } else { 1.0 })
                    .collect();
                let mut a: Vec<f64> = (0..n * n)
                    .map(|i| g[i] * dk[i % n] + if i % (n + 1) == 0 { 1.0 } else { 0.0 })
                    .collect();
                let mut exact = x0.clone();
                assert!(solve_dense(&mut a, &mut exact, n));
                let mut x = x0.clone();
                assert!(solve_neumann(&gt, &dk, &mut x, n), "n = {n}, ρ = {target}");
                let scale = x0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for i in 0..n {
                    assert!(
                        // The truncation bound plus elimination's rounding.
                        (x[i] - exact[i]).abs() <= (NEUMANN_TOL + 1e-15) * scale,
                        "n = {n}, ρ = {target}, {i}: {} vs {}",
                        x[i],
                        exact[i]
                    );
                }
            }
            // Above the norm limit, or with a non-finite Δk: elimination's job, x untouched.
            for bad in [0.06 / norm1, f64::NAN] {
                let dk = vec![bad; n];
                let mut x = x0.clone();
                assert!(!solve_neumann(&gt, &dk, &mut x, n));
                assert_eq!(x, x0);
            }
        }
        // No fixed-size path for other mesh counts.
        let mut x = vec![1.0; 4];
        assert!(!solve_neumann(&[0.0; 16], &[0.0; 4], &mut x, 4));
    }

    #[test]
    fn dense_solve_solves() {
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let a0 = a.clone();
        let mut b = vec![3.0, 2.0, 4.0];
        let b0 = b.clone();
        assert!(solve_dense(&mut a, &mut b, 3));
        for r in 0..3 {
            let s: f64 = (0..3).map(|k| a0[r * 3 + k] * b[k]).sum();
            assert!((s - b0[r]).abs() < 1e-12);
        }
        // The fixed-size copies (n = 6, 8, 10, 12), with a zero leading pivot.
        for n in [6usize, 8, 10, 12] {
            let a0: Vec<f64> = (0..n * n)
                .map(|i| {
                    if i == 0 {
                        0.0
                    } else {
                        ((i * 7 % 11) as f64 - 5.0) / 3.0 + if i % (n + 1) == 0 { 4.0 } else { 0.0 }
                    }
                })
                .collect();
            let b0: Vec<f64> = (0..n).map(|i| i as f64 - 2.5).collect();
            let (mut a, mut b) = (a0.clone(), b0.clone());
            assert!(solve_dense(&mut a, &mut b, n));
            for r in 0..n {
                let s: f64 = (0..n).map(|k| a0[r * n + k] * b[k]).sum();
                assert!(
                    (s - b0[r]).abs() < 1e-10,
                    "n = {n}, row {r}: {s} vs {}",
                    b0[r]
                );
            }
        }
        // A near-identity mesh system takes the unpivoted path and solves it.
        let n = 8;
        let a0: Vec<f64> = (0..n * n)
            .map(|i| {
                let off = 0.02 * (((i * 5 % 13) as f64) - 6.0) / 6.0;
                if i % (n + 1) == 0 {
                    1.0 + off
                } else {
                    off
                }
            })
            .collect();
        let b0: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut b = b0.clone();
        assert!(solve_fixed::<8, 64>(&a0, &mut b));
        for r in 0..n {
            let s: f64 = (0..n).map(|k| a0[r * n + k] * b[k]).sum();
            assert!((s - b0[r]).abs() < 1e-14, "row {r}: {s} vs {}", b0[r]);
        }
    }
}
