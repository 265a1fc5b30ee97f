% Golden reference for tpgmm's linear quadratic tracking (tests/test_control.cpp): pbdlib-matlab's
% demo_TPMPC01 (batch LQR over a TP-GMM of [y; y'] on DataWithDeriv01.mat), re-run step by step
% under GNU Octave and written to reference.json with every double in %.17g (round-trips exactly).
%
% Written for tpgmm; calls pbdlib-matlab's own init_tensorGMM_kbins and EM_tensorGMM, which are not
% part of tpgmm. Run from pbdlib-matlab's demos/ folder (commit in README.md) with source(), not
% run() (run() changes to this script's folder, where data/DataWithDeriv01.mat is not):
%   octave --no-gui --eval "OUT='reference.json'; source('/path/to/data/pbdlib-tpmpc01/export.m')"
% OUT is the output file (default: reference.json in the current folder).
%
% Follows demo_TPMPC01 exactly for the reproductions in the demonstrations' own situations
% (n = 1..nbSamples); its "new situations" part draws random frames and is left out. In addition
% (NOT pbdlib output) the same batch problem with the frame precisions transformed as
% A^-T Sigma^-1 A^-1 ("corrected"), since the demo's A Sigma^-1 A' is the inverse of the projected
% covariance only for orthonormal A.
if ~exist('OUT', 'var'), OUT = 'reference.json'; end
addpath('./m_fcts/');

model.nbStates = 3; model.nbFrames = 2; model.nbVarPos = 2; model.nbDeriv = 2;
model.nbVar = model.nbVarPos * model.nbDeriv; model.rfactor = 1E-3; model.dt = 0.01;
nbData = 200;

% Dynamics (Taylor expansion of the integrator chain), as the demo builds them.
A1d = zeros(model.nbDeriv);
for i = 0:model.nbDeriv-1
  A1d = A1d + diag(ones(model.nbDeriv-i,1),i) * model.dt^i * 1/factorial(i);
end
B1d = zeros(model.nbDeriv,1);
for i = 1:model.nbDeriv
  B1d(model.nbDeriv-i+1) = model.dt^i * 1/factorial(i);
end
A = kron(A1d, eye(model.nbVarPos)); B = kron(B1d, eye(model.nbVarPos));
Su = zeros(model.nbVar*nbData, model.nbVarPos*(nbData-1));
Sx = kron(ones(nbData,1), eye(model.nbVar));
M = B;
for n = 2:nbData
  id1 = (n-1)*model.nbVar+1:nbData*model.nbVar;
  Sx(id1,:) = Sx(id1,:) * A;
  id1 = (n-1)*model.nbVar+1:n*model.nbVar;
  id2 = 1:(n-1)*model.nbVarPos;
  Su(id1,id2) = M;
  M = [A*M(:,1:model.nbVarPos), M];
end
R = kron(eye(nbData-1), eye(model.nbVarPos) * model.rfactor);

% Data with derivatives in every frame, as the demo computes them.
load('data/DataWithDeriv01.mat');
Dm = (diag(ones(1,nbData-1),-1) - eye(nbData)) / model.dt;
Dm(end,end) = 0;
Data = zeros(model.nbVar, model.nbFrames, nbSamples*nbData);
for n = 1:nbSamples
  s(n).Data = zeros(model.nbVar, model.nbFrames, nbData);
  DataTmp = s(n).Data0;
  for k = 1:model.nbDeriv-1
    DataTmp = [DataTmp; s(n).Data0*Dm^k];
  end
  for m = 1:model.nbFrames
    s(n).Data(:,m,:) = s(n).p(m).A \ (DataTmp - repmat(s(n).p(m).b, 1, nbData));
    Data(:,m,(n-1)*nbData+1:n*nbData) = s(n).Data(:,m,:);
  end
end

model = init_tensorGMM_kbins(s, model);
model = EM_tensorGMM(Data, model);
for m = 1:model.nbFrames
  for i = 1:model.nbStates
    model.invSigma(:,:,m,i) = inv(model.Sigma(:,:,m,i));
  end
end

% JSON helpers: numbers in %.17g.
num = @(x) regexprep(sprintf('%.17g,', x), ',$', '');
vecj = @(v) ['[' num(v(:)') ']'];
function s = matj(M)
  rows = cell(1, size(M,1));
  for a = 1:size(M,1), rows{a} = ['[' regexprep(sprintf('%.17g,', M(a,:)), ',$', '') ']']; end
  s = ['[' strjoin(rows, ',') ']'];
end
function s = listj(c)
  s = ['[' strjoin(c, ',') ']'];
end

% Batch LQR of the demo for frames p, state sequence q, start X and per-frame precisions P{m}(:,:,i).
function [x, u] = batch_lqr(model, nbData, Su, Sx, R, Mu, Prec, q, X)
  Q = zeros(model.nbVar*nbData); rq = zeros(model.nbVar*nbData,1);
  for m = 1:model.nbFrames
    MuQ = reshape(Mu{m}(:,q), model.nbVar*nbData, 1);
    Qm = (kron(ones(nbData,1), eye(model.nbVar)) * reshape(Prec{m}(:,:,q), model.nbVar, ...
         model.nbVar*nbData)) .* kron(eye(nbData), ones(model.nbVar));
    Q = Q + Qm;
    rq = rq + Qm * (MuQ - Sx*X);
  end
  Rq = Su' * Q * Su + R;
  u = Rq \ (Su' * rq);
  x = reshape(Sx*X + Su*u, model.nbVar, nbData);
  u = reshape(u, model.nbVarPos, nbData-1);
end

demos = cell(1, nbSamples);
X = [s(1).Data0(:,1); zeros(model.nbVarPos,1)];  % the demo starts every reproduction here
for n = 1:nbSamples
  Mu = cell(1, model.nbFrames); Prec = Mu; PrecOk = Mu;
  for m = 1:model.nbFrames
    for i = 1:model.nbStates
      Mu{m}(:,i) = s(n).p(m).A * model.Mu(:,m,i) + s(n).p(m).b;
      Prec{m}(:,:,i) = s(n).p(m).A * model.invSigma(:,:,m,i) * s(n).p(m).A';
      PrecOk{m}(:,:,i) = s(n).p(m).A' \ model.invSigma(:,:,m,i) / s(n).p(m).A;
    end
  end
  [~, q] = max(model.Pix(:,(n-1)*nbData+1:n*nbData), [], 1);
  [x, u] = batch_lqr(model, nbData, Su, Sx, R, Mu, Prec, q, X);
  [xc, uc] = batch_lqr(model, nbData, Su, Sx, R, Mu, PrecOk, q, X);
  frames = cell(1, model.nbFrames); proj = frames;
  for m = 1:model.nbFrames
    frames{m} = ['{"A":' matj(s(n).p(m).A) ',"b":' vecj(s(n).p(m).b) '}'];
    mus = cell(1, model.nbStates); precs = mus;
    for i = 1:model.nbStates
      mus{i} = vecj(Mu{m}(:,i)); precs{i} = matj(Prec{m}(:,:,i));
    end
    proj{m} = ['{"mu":' listj(mus) ',"precision":' listj(precs) '}'];
  end
  demos{n} = sprintf(['{"name":"demo%02d","y":%s,"frames":%s,"q":%s,"projected":%s,' ...
    '"x1":%s,"x":%s,"u":%s,"corrected":{"x":%s,"u":%s}}'], n, matj(s(n).Data0'), ...
    listj(frames), vecj(q), listj(proj), vecj(X), matj(x'), matj(u'), matj(xc'), matj(uc'));
end

mus = cell(1, model.nbFrames); sigmas = mus;
for m = 1:model.nbFrames
  mi = cell(1, model.nbStates); si = mi;
  for i = 1:model.nbStates
    mi{i} = vecj(model.Mu(:,m,i)); si{i} = matj(model.Sigma(:,:,m,i));
  end
  mus{m} = listj(mi); sigmas{m} = listj(si);
end
settings = sprintf(['{"nbStates":%d,"nbFrames":%d,"nbVarPos":%d,"nbDeriv":%d,"rfactor":%.17g,' ...
  '"dt":%.17g,"nbData":%d,"init":"init_tensorGMM_kbins","octave":"%s"}'], model.nbStates, ...
  model.nbFrames, model.nbVarPos, model.nbDeriv, model.rfactor, model.dt, nbData, OCTAVE_VERSION);
json = sprintf(['{"format":"tpgmm.reference.lqt","version":1,' ...
  '"source":"pbdlib-matlab@38cbda644f260258a62d13b9ee892094c71053f2:demos/demo_TPMPC01.m ' ...
  'on demos/data/DataWithDeriv01.mat (GPL-3)","settings":%s,"A":%s,"B":%s,' ...
  '"model":{"priors":%s,"mu":%s,"sigma":%s},"demos":%s}\n'], settings, matj(A), matj(B), ...
  vecj(model.Priors), listj(mus), listj(sigmas), listj(demos));
fid = fopen(OUT, 'w'); fputs(fid, json); fclose(fid);
printf('wrote %s\n', OUT);
