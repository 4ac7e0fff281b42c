function export_tdnn(net, matfile, channels, sample_rate_hz)
%EXPORT_TDNN Save a trained timedelaynet (or narxnet) in the ins model format.
%
%   export_tdnn(net, 'tdnn.mat')
%   export_tdnn(net, 'tdnn.mat', {'gyr_x','gyr_y','gyr_z','acc_x','acc_y','acc_z'}, 86)
%
% then, outside MATLAB (MATLAB cannot write .npz):
%
%   python tools/mat_to_npz.py tdnn.mat tdnn.npz
%
% The .mat holds one variable per array of docs/model-format.md, with the same
% names and meaning: IW = net.IW{1,1} (hidden x channels*delays, columns grouped
% by delay as the tapped delay line stacks them), b1 = net.b{1}, LW = net.LW{2,1},
% b2 = net.b{2}, the delays, the removeconstantrows and mapminmax settings of
% inputs and outputs (indices converted to 0-based), the transfer functions,
% the channel names (one comma-separated string) and the sample rate.
%
% channels: raw input channel names in the order of the rows of the training
% inputs (default: the thesis' gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z, deg/s and g).
% sample_rate_hz: the rate of the training data (default 86, the thesis' IMU).
%
% Supported: two layers (hidden, output), input processing by removeconstantrows
% and/or mapminmax in any order, the same for outputs, and NARX feedback either
% open loop (net.IW{1,2}) or closed loop (net.LW{1,2}). Anything else is an error.

if nargin < 3 || isempty(channels)
    channels = {'gyr_x', 'gyr_y', 'gyr_z', 'acc_x', 'acc_y', 'acc_z'};
end
if nargin < 4 || isempty(sample_rate_hz)
    sample_rate_hz = 86;
end
if net.numLayers ~= 2
    error('export_tdnn: expected 2 layers (hidden, output), found %d', net.numLayers);
end
if ~net.inputConnect(1, 1) || ~net.layerConnect(2, 1) || ~net.outputConnect(2)
    error('export_tdnn: expected input 1 -> layer 1 -> layer 2 -> output');
end
if net.inputs{1}.size ~= numel(channels)
    error('export_tdnn: the net has %d inputs but %d channel names were given', ...
        net.inputs{1}.size, numel(channels));
end

s = struct();
s.format = 'ins-tdnn/1';
s.name = net.name;
s.channels = strjoin(channels, ',');
s.sample_rate_hz = double(sample_rate_hz);
s.input_delays = double(net.inputWeights{1, 1}.delays);

[keep, mm] = process_settings(net.inputs{1}.processFcns, net.inputs{1}.processSettings, ...
    net.inputs{1}.size, 'input');
s.in_keep = keep - 1;
if ~isempty(mm)
    s.in_xmin = mm.xmin; s.in_xmax = mm.xmax; s.in_ymin = mm.ymin; s.in_ymax = mm.ymax;
end

s.IW = net.IW{1, 1};
s.b1 = net.b{1};
s.transfer1 = net.layers{1}.transferFcn;
s.LW = net.LW{2, 1};
s.b2 = net.b{2};
s.transfer2 = net.layers{2}.transferFcn;

K = net.outputs{2}.size;
[okeep, omm, ovalue] = process_settings(net.outputs{2}.processFcns, net.outputs{2}.processSettings, ...
    K, 'output');
if ~isempty(omm)
    s.out_xmin = omm.xmin; s.out_xmax = omm.xmax; s.out_ymin = omm.ymin; s.out_ymax = omm.ymax;
end
if numel(okeep) < K
    s.out_keep = okeep - 1;
    s.out_const = ovalue;
end

% NARX feedback (thesis 5.4)
if net.numInputs >= 2 && net.inputConnect(1, 2)
    % open loop: the fed-back series is input 2, with its own processing
    s.feedback_delays = double(net.inputWeights{1, 2}.delays);
    s.FW = net.IW{1, 2};
    [fkeep, fmm] = process_settings(net.inputs{2}.processFcns, net.inputs{2}.processSettings, ...
        net.inputs{2}.size, 'feedback input');
    if numel(fkeep) < K
        error('export_tdnn: removeconstantrows removed a feedback row; not supported');
    end
    if ~isempty(fmm)
        s.fb_xmin = fmm.xmin; s.fb_xmax = fmm.xmax; s.fb_ymin = fmm.ymin; s.fb_ymax = fmm.ymax;
    end
elseif net.layerConnect(1, 2)
    % closed loop: layer 2's (normalised) output feeds back; the output
    % mapminmax applied to the outputs gives exactly that value back
    if numel(okeep) < K
        error('export_tdnn: closed-loop NARX with constant output rows is not supported');
    end
    s.feedback_delays = double(net.layerWeights{1, 2}.delays);
    s.FW = net.LW{1, 2};
    if ~isempty(omm)
        s.fb_xmin = omm.xmin; s.fb_xmax = omm.xmax; s.fb_ymin = omm.ymin; s.fb_ymax = omm.ymax;
    end
end

save(matfile, '-struct', 's', '-v7');
end

function [keep, mm, value] = process_settings(fcns, settings, rows, what)
% Walk MATLAB's process functions; return the kept rows (1-based, of the raw
% rows), the mapminmax settings restricted to them, and the constant value of
% every raw row (for removeconstantrows' reverse on outputs).
keep = 1:rows;
mm = [];
value = zeros(rows, 1);
for i = 1:numel(fcns)
    st = settings{i};
    switch fcns{i}
        case 'removeconstantrows'
            value(keep(st.remove)) = st.value;
            keep = keep(st.keep);
            if ~isempty(mm)
                mm.xmin = mm.xmin(st.keep); mm.xmax = mm.xmax(st.keep);
            end
        case 'mapminmax'
            if ~isempty(mm)
                error('export_tdnn: two mapminmax steps on the %s', what);
            end
            mm = struct('xmin', st.xmin(:), 'xmax', st.xmax(:), 'ymin', st.ymin, 'ymax', st.ymax);
        otherwise
            error('export_tdnn: %s processing function %s is not supported', what, fcns{i});
    end
end
end
