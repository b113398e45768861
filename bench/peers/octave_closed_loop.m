% Peer for bench/closed_loop_bench: the same closed loop computed the way a user of GNU Octave's
% control package would, with feedback() and freqresp().
%
%   octave-cli --no-gui bench/peers/octave_closed_loop.m PLANT.json SETTINGS FREQUENCIES
%
% Reads a metabeam.statespace/1 plant, closes u = d - C(s) y with identical resonant low-pass
% controllers C(s) = sigma g/(s^2/wc^2 + 2 zeta s/wc + 1) for SETTINGS different gains, evaluates
% the closed loop on FREQUENCIES log-spaced points from 1 Hz to 2 kHz, forms T = column 1 and
% the ratios x_k/x_1, and prints the throughput as "evaluations_per_second: N" (one evaluation
% = one frequency x one controller setting), plus x_n/x_1 at the first setting's middle frequency
% so that the result can be checked against metabeam.
pkg load control
args = argv();
plant = jsondecode(fileread(args{1}));
settings = str2double(args{2});
nf = str2double(args{3});
% The loop block: actuator inputs to sensor outputs (0-based indices in the file).
P = ss(plant.A, plant.B(:, plant.actuators + 1), plant.C(plant.sensors + 1, :), ...
       plant.D(plant.sensors + 1, plant.actuators + 1));
n = numel(plant.actuators);
w = 2 * pi * logspace(0, log10(2000), nf);
wc = 2 * pi * 500; zeta = 0.1; sigma = -1;
gains = linspace(0.5, 8.0, settings);
tic;
for s = 1:settings
  c = tf(sigma * gains(s), [1 / wc^2, 2 * zeta / wc, 1]);
  K = c;
  for i = 2:n
    K = append(K, c);
  end
  T = feedback(P, K);
  H = freqresp(T, w);
  t = squeeze(H(:, 1, :));
  ratio = t ./ t(1, :);
  if s == 1
    mid = floor(nf / 2) + 1;
    first = ratio(n, mid);
  end
end
elapsed = toc;
printf("evaluations_per_second: %.6g\n", settings * nf / elapsed);
printf("check_ratio: %.17g %.17g at %.17g Hz, gain %.17g\n", real(first), imag(first), w(mid) / (2 * pi), gains(1));
