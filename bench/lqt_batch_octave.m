% pbdlib-matlab demo_TPMPC01's batch LQR, timed under GNU Octave on the problem size of
% bench/bench_control.cpp (T = 200, D = 2, order 2: a 398 x 398 system), for the side-by-side
% table of issue 20. The formulas are the demo's (pbdlib-matlab 38cbda6, demos/demo_TPMPC01.m):
% Su, Sx built as there, then u = (Su' Q Su + R) \ (Su' Q (Mu - Sx X)). The targets are random
% symmetric positive definite precisions (the solve's cost does not depend on their values).
% Run: octave --no-gui bench/lqt_batch_octave.m    (prints the median of 50 runs, and min/max)
nbData = 200; nbVarPos = 2; nbDeriv = 2; nbVar = nbVarPos * nbDeriv; dt = 0.01; rfactor = 1e-3;
A1d = zeros(nbDeriv);
for i = 0:nbDeriv-1
  A1d = A1d + diag(ones(nbDeriv-i,1),i) * dt^i * 1/factorial(i);
end
B1d = zeros(nbDeriv,1);
for i = 1:nbDeriv
  B1d(nbDeriv-i+1) = dt^i * 1/factorial(i);
end
A = kron(A1d, eye(nbVarPos)); B = kron(B1d, eye(nbVarPos));
R = kron(eye(nbData-1), eye(nbVarPos) * rfactor);
rand('seed', 20); randn('seed', 20);
Q = zeros(nbVar*nbData);
for k = 1:nbData
  W = randn(nbVar);
  id = (k-1)*nbVar+1:k*nbVar;
  Q(id,id) = W*W' + 1e-3*eye(nbVar);
end
Mu = randn(nbVar*nbData, 1);
X = [randn(nbVarPos,1); zeros(nbVarPos,1)];

runs = 50; times = zeros(1, runs);
for n = 1:runs
  t0 = tic;
  % Su and Sx as the demo builds them (part of its cost per reproduction).
  Su = zeros(nbVar*nbData, nbVarPos*(nbData-1));
  Sx = kron(ones(nbData,1), eye(nbVar));
  M = B;
  for k = 2:nbData
    id1 = (k-1)*nbVar+1:nbData*nbVar;
    Sx(id1,:) = Sx(id1,:) * A;
    id1 = (k-1)*nbVar+1:k*nbVar;
    id2 = 1:(k-1)*nbVarPos;
    Su(id1,id2) = M;
    M = [A*M(:,1:nbVarPos), M];
  end
  Rq = Su' * Q * Su + R;
  rq = Su' * Q * (Mu - Sx*X);
  u = Rq \ rq;
  x = reshape(Sx*X + Su*u, nbVar, nbData);
  times(n) = toc(t0);
end
st = sort(times);
printf('pbdlib batch LQR (T = %d, D = %d, order %d, %d x %d system): median %.3f ms, min %.3f, max %.3f (%d runs, Octave %s)\n', ...
  nbData, nbVarPos, nbDeriv, size(Rq,1), size(Rq,2), 1e3*st(ceil(runs/2)), 1e3*st(1), 1e3*st(end), ...
  runs, OCTAVE_VERSION);
